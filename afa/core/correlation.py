"""Correlations of small samples: exact permutation tests, their critical values, intervals only where they mean something.

Part of the statistics of ``afa.core.stats`` (which re-exports every name here). Correlation p-values are
exact permutation p-values up to ``EXACT_MAX_N`` points and a seeded Monte Carlo permutation test (with its
standard error) above; the critical value of a sample comes from the same test as its p-value.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import permutations
from typing import Any

import numpy as np
from scipy import stats as sps

__all__ = ["correlation", "permutation_test", "critical_value", "EXACT_MAX_N", "MIN_CI_POINTS",
           "CORRELATION_METHODS", "CORRELATION_CI_METHOD"]  # fmt: skip

# --------------------------------------------------------------------------------------------------
# correlations: exact permutation tests, critical values, intervals only where they mean something
# --------------------------------------------------------------------------------------------------
#: Up to this many points every ordering is enumerated (9! = 362,880); above it a seeded Monte Carlo test.
EXACT_MAX_N = 9
#: Below this many points a correlation gets no interval: a pair bootstrap of 3-5 points is degenerate
#: (at n = 3 a third of the resamples repeat one point and most of the rest have two distinct points).
MIN_CI_POINTS = 6
CORRELATION_METHODS = ("pearson", "spearman", "kendall")
CORRELATION_CI_METHOD = "percentile pair bootstrap (pairs resampled with replacement; constant resamples dropped)"


@lru_cache(maxsize=EXACT_MAX_N + 1)
def _all_orderings(n: int) -> np.ndarray:
    """Every permutation of ``range(n)`` as an (n!, n) int array (cached; 9! x 9 bytes at most)."""
    return np.array(list(permutations(range(n))), dtype=np.int8 if n <= 127 else np.int64)


def _prepare(x: np.ndarray, method: str) -> np.ndarray:
    """What the coefficient correlates: the values (Pearson), their mid-ranks (Spearman), themselves (Kendall)."""
    return sps.rankdata(x, axis=-1) if method == "spearman" else np.asarray(x, dtype=float)


def _coefficients(x: np.ndarray, ys: np.ndarray, method: str) -> np.ndarray:
    """The coefficient of ``x`` (n,) with each row of ``ys`` (B, n); NaN where a side is constant."""
    if method == "kendall":
        i, j = np.triu_indices(x.size, 1)
        sx = np.sign(x[j] - x[i])
        sy = np.sign(ys[:, j] - ys[:, i])
        with np.errstate(invalid="ignore", divide="ignore"):  # tau-b: ties counted as in scipy
            return (sy * sx).sum(axis=1) / np.sqrt(np.abs(sx).sum() * np.abs(sy).sum(axis=1))
    xc = _prepare(x, method)
    xc = xc - xc.mean()
    yc = _prepare(ys, method)
    yc = yc - yc.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (yc @ xc) / np.sqrt((xc * xc).sum() * (yc * yc).sum(axis=1))


def _null_distribution(xa: np.ndarray, ya: np.ndarray, method: str, reps: int, seed: int) -> tuple[np.ndarray, bool]:
    """The coefficients of ``xa`` with the orderings of ``ya`` the test uses, and whether they are all of them."""
    n = xa.size
    if n <= EXACT_MAX_N:
        return _coefficients(xa, ya[_all_orderings(n)], method), True
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    rng = np.random.default_rng(seed)
    parts = []
    for start in range(0, reps, 4096):
        perm = rng.permuted(np.broadcast_to(ya, (min(4096, reps - start), n)), axis=1)
        parts.append(_coefficients(xa, perm, method))
    return np.concatenate(parts), False


def _tail(null_abs: np.ndarray, values: np.ndarray, exact: bool, tol: np.ndarray) -> np.ndarray:
    """The permutation p-value of each |r| in ``values``: exact share of ``|null| >= v``, or (1 + hits) / (1 + N)."""
    ordered = np.sort(null_abs)
    hits = ordered.size - np.searchsorted(ordered, values - tol, side="left")
    return hits / ordered.size if exact else (1 + hits) / (1 + ordered.size)


def permutation_test(x: np.ndarray | list, y: np.ndarray | list, method: str = "spearman", reps: int = 100_000,
                     seed: int = 0, alpha: float = 0.05) -> dict[str, Any]:  # fmt: skip
    """Two-sided permutation p-value of no association: P(|r(x, y_perm)| >= |r(x, y)|) under shuffling y.

    Exact up to :data:`EXACT_MAX_N` points: every one of the n! orderings of ``y`` is evaluated (with
    n = 3 the smallest possible p is 2/6 = 1/3; with n <= 4 no coefficient reaches p < 0.05). Above it,
    ``reps`` orderings drawn by a generator seeded with ``seed``; p = (1 + hits) / (1 + reps) (Phipson &
    Smyth 2010, never 0) with its Monte Carlo standard error ``sqrt(p (1 - p) / reps)``.

    The critical value comes from the same test: the smallest |r| among the orderings whose p-value (computed
    as the observed one's) is <= ``alpha``; NaN when none is (n <= 4, every method). For Pearson it depends
    on the data (the permutation test conditions on the values), so no data-free table gives it.

    Returns:
        ``dict(rho, p, p_method ("exact" or "monte carlo, N orderings"), p_mc_se (0 when exact), critical, n)``.
    """
    if method not in CORRELATION_METHODS:
        raise ValueError(f"method must be one of {CORRELATION_METHODS}, got {method!r}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    xa, ya = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
    n = xa.size
    rho = float(_coefficients(xa, ya[None, :], method)[0])
    if not np.isfinite(rho):
        return {"rho": float("nan"), "p": float("nan"), "p_method": "undefined (constant side)", "p_mc_se": 0.0,
                "critical": float("nan"), "n": n}  # fmt: skip
    null, exact = _null_distribution(xa, ya, method, reps, seed)
    null_abs = np.abs(null[np.isfinite(null)])
    tol = lambda v: 1e-12 * np.maximum(1.0, np.abs(v))  # noqa: E731 - equal coefficients of different orderings
    p = float(_tail(null_abs, np.array([abs(rho)]), exact, tol(np.array([abs(rho)])))[0])
    cands = np.unique(null_abs)
    ok = cands[_tail(null_abs, cands, exact, tol(cands)) <= alpha]
    critical = float(ok.min()) if ok.size else float("nan")
    if exact:
        return {"rho": rho, "p": p, "p_method": "exact", "p_mc_se": 0.0, "critical": critical, "n": n}
    return {"rho": rho, "p": p, "p_method": f"monte carlo, {reps} orderings", "p_mc_se": float(np.sqrt(p * (1 - p) / reps)),
            "critical": critical, "n": n}  # fmt: skip


@lru_cache(maxsize=256)
def critical_value(n: int, method: str = "spearman", alpha: float = 0.05, reps: int = 200_000, seed: int = 0) -> float:
    """The smallest |r| that the two-sided permutation test at level ``alpha`` rejects with ``n`` untied points.

    Spearman and Kendall only: their permutation distribution with untied values does not depend on the
    data (exact up to :data:`EXACT_MAX_N`, seeded Monte Carlo above), so this is the smallest ``c`` with
    ``P(|r| >= c) <= alpha``; NaN when no value reaches it (n <= 4 for alpha = 0.05). Published two-sided
    0.05 values: Spearman n = 7: 0.786; Kendall n = 7: 0.714. The critical value of a given sample (Pearson,
    or ties) is :func:`permutation_test`'s ``critical``, from the test that gives its p-value.

    Raises:
        ValueError: for Pearson, whose permutation critical value depends on the data (the t-table's 0.997 at
            n = 3 is a threshold the exact test, whose smallest p is 1/3, cannot reach).
    """
    if method not in CORRELATION_METHODS:
        raise ValueError(f"method must be one of {CORRELATION_METHODS}, got {method!r}")
    if method == "pearson":
        raise ValueError("Pearson's permutation critical value depends on the data; use permutation_test(x, y, "
                         "'pearson')['critical'] (or correlation()['critical']) for a sample")  # fmt: skip
    if n < 3:
        raise ValueError(f"need at least 3 points for a critical value, got {n}")
    base = np.arange(n, dtype=float)
    return permutation_test(base, base, method, reps=reps, seed=seed, alpha=alpha)["critical"]


def correlation(
    x: np.ndarray | list,
    y: np.ndarray | list,
    method: str = "pearson",
    reps: int = 1000,
    seed: int = 0,
    alpha: float = 0.05,
    perm_reps: int = 100_000,
) -> dict[str, Any]:
    """Correlation of paired samples: permutation p-value and critical value, and an interval where one means something.

    Args:
        x, y: paired 1-D samples of equal length (>= 3).
        method: ``"pearson"``, ``"spearman"`` or ``"kendall"``.
        reps: bootstrap replicates of the interval (pairs resampled with replacement).
        seed: seed of the bootstrap and of a Monte Carlo permutation test.
        alpha: 1 - coverage of the interval and level of the critical value.
        perm_reps: orderings of the Monte Carlo permutation test above :data:`EXACT_MAX_N` points.

    Returns:
        ``dict(rho, lo, hi, p, p_method, p_mc_se, critical, ci_method, n)``: the coefficient; its percentile
        pair-bootstrap interval (:data:`CORRELATION_CI_METHOD`) for n >= :data:`MIN_CI_POINTS`, NaN below (and
        ``ci_method`` says why); the two-sided permutation p-value (:func:`permutation_test`); the critical
        |r| at ``alpha`` of the same permutation test (NaN where no ordering reaches it); the number of pairs.
    """
    if method not in CORRELATION_METHODS:
        raise ValueError(f"method must be one of {CORRELATION_METHODS}, got {method!r}")
    xa = np.asarray(x, dtype=float).ravel()
    ya = np.asarray(y, dtype=float).ravel()
    if xa.shape != ya.shape:
        raise ValueError(f"x and y must have the same length, got {xa.size} and {ya.size}")
    n = xa.size
    if n < 3:
        raise ValueError(f"need at least 3 pairs for a correlation, got {n}")
    if not (np.isfinite(xa).all() and np.isfinite(ya).all()):
        raise ValueError("x and y must be finite")
    test = permutation_test(xa, ya, method, perm_reps, seed, alpha)
    out = {"rho": test["rho"], "lo": float("nan"), "hi": float("nan"), "p": test["p"], "p_method": test["p_method"],
           "p_mc_se": test["p_mc_se"], "critical": test["critical"], "n": int(n)}  # fmt: skip
    if n < MIN_CI_POINTS:
        return out | {"ci_method": f"none: n = {n} < {MIN_CI_POINTS} points (a pair bootstrap is degenerate)"}
    if not np.isfinite(test["rho"]):
        return out | {"ci_method": "none: constant side"}
    idx = np.random.default_rng(seed).integers(0, n, size=(reps, n))
    boot = np.array([_coefficients(xa[i], ya[i][None, :], method)[0] for i in idx]) if method == "kendall" else \
        _pair_boot(xa[idx], ya[idx], method)  # fmt: skip
    boot = boot[np.isfinite(boot)]
    if boot.size:
        out["lo"], out["hi"] = (float(v) for v in np.percentile(boot, [100 * alpha / 2, 100 * (1 - alpha / 2)]))
    return out | {"ci_method": CORRELATION_CI_METHOD}


def _pair_boot(bx: np.ndarray, by: np.ndarray, method: str) -> np.ndarray:
    """Pearson / Spearman coefficient of each row pair of (reps, n) resamples; NaN for a constant row."""
    bx, by = _prepare(bx, method), _prepare(by, method)
    bx = bx - bx.mean(axis=1, keepdims=True)
    by = by - by.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (bx * by).sum(axis=1) / np.sqrt((bx * bx).sum(axis=1) * (by * by).sum(axis=1))
