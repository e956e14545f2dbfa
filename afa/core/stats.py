"""Aggregate statistics for the study: IQM, stratified-bootstrap intervals, paired differences, correlations.

Conventions follow rliable (Agarwal et al., 2021): a score matrix is (runs x tasks) and the stratified
bootstrap resamples runs with replacement independently within each task (column). Two IQMs: ``task_iqm``,
the paper's ("IQM success rate ... averaged across tasks": the 25%-trimmed mean over the runs of each task,
then the mean over tasks) and ``iqm``, rliable's pooled IQM over every entry of the matrix (which can trim
whole easy or hard tasks). Correlation p-values are exact permutation p-values up to ``EXACT_MAX_N`` points
and a seeded Monte Carlo permutation test (with its standard error) above. Unlike rliable, which draws from the global ``np.random``
state whatever ``random_state`` says, every function here owns a ``np.random.Generator`` built from its
``seed`` argument, so the same call always gives the same interval.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache
from itertools import permutations
from typing import Any

import numpy as np
from scipy import stats as sps

__all__ = ["iqm", "task_iqm", "mean_score", "stratified_bootstrap_ci", "interval_flag", "paired_bootstrap",
           "correlation", "permutation_test", "critical_value", "as_score_matrix", "EXACT_MAX_N", "MIN_CI_POINTS",
           "CORRELATION_METHODS", "CORRELATION_CI_METHOD"]

Stat = Callable[[np.ndarray], float]

# Bootstrap replicates are evaluated in blocks of this many (runs x tasks) matrices at once.
_BLOCK = 512


def as_score_matrix(scores: np.ndarray | list) -> np.ndarray:
    """Return ``scores`` as a finite float (runs, tasks) matrix; a 1-D input is one task.

    Raises:
        ValueError: if it is empty, has more than two dimensions or contains NaN/inf.
    """
    arr = np.asarray(scores, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"scores must be (runs, tasks); got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError("scores is empty")
    if not np.isfinite(arr).all():
        raise ValueError("scores contain NaN or inf; drop missing runs before aggregating")
    return arr


def iqm(scores: np.ndarray | list) -> float:
    """Interquartile mean: the mean of the middle 50% of all entries (``trim_mean(x, 0.25)``).

    Args:
        scores: (runs, tasks) matrix or any array; all entries are pooled.
    """
    arr = np.asarray(scores, dtype=float).ravel()
    if arr.size == 0:
        raise ValueError("scores is empty")
    return float(sps.trim_mean(arr, 0.25, axis=None))


def task_iqm(scores: np.ndarray | list) -> float:
    """The paper's IQM: per task (column) the 25%-trimmed mean over its runs, then the mean over tasks.

    With 3 runs a task trims nothing (``int(0.25 * 3) = 0``), so it is the mean of that task; a 1-D input
    is one task.
    """
    arr = as_score_matrix(scores)
    return float(np.mean(sps.trim_mean(arr, 0.25, axis=0)))


def mean_score(scores: np.ndarray | list) -> float:
    """Plain mean over all entries (for comparison with papers that report means)."""
    return float(np.mean(np.asarray(scores, dtype=float)))


def _batched_stat(stat: Stat, batch: np.ndarray) -> np.ndarray:
    """Evaluate ``stat`` on each (runs, tasks) matrix of ``batch`` (B, runs, tasks) -> (B,)."""
    flat = batch.reshape(batch.shape[0], -1)
    if stat is iqm:
        return sps.trim_mean(flat, 0.25, axis=1)
    if stat is task_iqm:
        return sps.trim_mean(batch, 0.25, axis=1).mean(axis=1)
    if stat is mean_score:
        return flat.mean(axis=1)
    return np.array([stat(m) for m in batch], dtype=float)


def stratified_bootstrap_ci(
    scores: np.ndarray | list,
    stat: Stat = iqm,
    reps: int = 2000,
    seed: int = 0,
    alpha: float = 0.05,
) -> tuple[float, float]:
    """Percentile interval of ``stat`` under the stratified bootstrap over runs within each task.

    Each replicate draws, for every task independently, ``runs`` run indices with replacement
    (exactly rliable's ``StratifiedBootstrap``), evaluates ``stat`` on the resampled matrix, and the
    interval is the (alpha/2, 1 - alpha/2) percentiles of the replicates (rliable's default
    ``percentile`` method).

    Args:
        scores: (runs, tasks) matrix; a 1-D array is taken as one task.
        stat: statistic of a (runs, tasks) matrix; ``iqm`` (default) and ``mean_score`` are vectorised.
        reps: number of bootstrap replicates.
        seed: seed of the generator that draws the replicates (same seed -> same interval).
        alpha: 1 - coverage.

    Returns:
        (lo, hi).
    """
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    arr = as_score_matrix(scores)
    n_runs, n_tasks = arr.shape
    rng = np.random.default_rng(seed)
    cols = np.arange(n_tasks)[None, None, :]
    values = np.empty(reps, dtype=float)
    for start in range(0, reps, _BLOCK):
        b = min(_BLOCK, reps - start)
        idx = rng.integers(0, n_runs, size=(b, n_runs, n_tasks))  # run index per (rep, slot, task)
        values[start : start + b] = _batched_stat(stat, arr[idx, cols])
    lo, hi = np.percentile(values, [100 * alpha / 2, 100 * (1 - alpha / 2)])
    return float(lo), float(hi)


def interval_flag(n_runs: int, lo: float, hi: float) -> str:
    """Why a bootstrap interval must not be read as certainty ("" when nothing to say).

    ``degenerate``: every resample gave the same value (``lo == hi``: all runs of every task agree, or one
    run); ``few seeds``: with ``n_runs <= 3`` the percentile interval takes only a handful of values and
    understates the spread (3 runs give 10 distinct resamples per task).
    """
    flags = []
    if np.isfinite(lo) and np.isfinite(hi) and hi - lo <= 1e-12:
        flags.append("degenerate: all resamples equal")
    if n_runs <= 3:
        flags.append(f"{n_runs} seed{'s' if n_runs != 1 else ''}: too few for a bootstrap interval")
    return "; ".join(flags)


def paired_bootstrap(
    treated: Sequence[np.ndarray], baseline: Sequence[np.ndarray], reps: int = 2000, seed: int = 0,
    alpha: float = 0.05, stat: Stat = mean_score,
) -> dict[str, float]:  # fmt: skip
    """Two policies' ``stat`` averaged over blocks, their paired difference and ratio, with intervals.

    Each block is one PVR's (seeds x tasks) success matrix of the treated and the baseline pooling, the
    same (seed, task) in the same cell. The statistic of a side is the mean over blocks of each block's
    ``stat`` (``mean_score``, default, or ``task_iqm`` / ``iqm``; every PVR weighs the same). Each replicate
    resamples the seeds of each (block, task) with replacement and applies the **same** draw to both
    sides, which keeps the pairing; the draws do not depend on ``stat``, so two calls with one seed and
    two statistics see the same resamples.

    Returns:
        ``dict(treated, baseline, diff, ci_low, ci_high, ratio, ratio_low, ratio_high, base_low,
        base_high, treated_low, treated_high)``; the ratio is NaN where the baseline's value is 0 (replicates
        with a zero baseline are left out of its interval).
    """
    if len(treated) != len(baseline) or not treated:
        raise ValueError("paired_bootstrap needs one baseline matrix per treated matrix, at least one")
    rng = np.random.default_rng(seed)
    t_reps = np.zeros(reps)
    b_reps = np.zeros(reps)
    t_hat = b_hat = 0.0
    for a, b in zip(treated, baseline):
        a, b = as_score_matrix(a), as_score_matrix(b)
        if a.shape != b.shape:
            raise ValueError(f"paired matrices differ in shape: {a.shape} vs {b.shape}")
        n_runs, n_tasks = a.shape
        idx = rng.integers(0, n_runs, size=(reps, n_runs, n_tasks))  # (rep, slot, task): the same for both
        cols = np.arange(n_tasks)[None, None, :]
        t_reps += _batched_stat(stat, a[idx, cols])
        b_reps += _batched_stat(stat, b[idx, cols])
        t_hat += stat(a)
        b_hat += stat(b)
    k = len(treated)
    t_reps, b_reps, t_hat, b_hat = t_reps / k, b_reps / k, t_hat / k, b_hat / k
    q = [100 * alpha / 2, 100 * (1 - alpha / 2)]
    d_lo, d_hi = np.percentile(t_reps - b_reps, q)
    ok = b_reps > 0
    r_lo, r_hi = np.percentile(t_reps[ok] / b_reps[ok], q) if ok.any() else (np.nan, np.nan)
    t_lo, t_hi = np.percentile(t_reps, q)
    b_lo, b_hi = np.percentile(b_reps, q)
    return dict(treated=float(t_hat), baseline=float(b_hat), diff=float(t_hat - b_hat), ci_low=float(d_lo),
                ci_high=float(d_hi), ratio=float(t_hat / b_hat) if b_hat > 0 else float("nan"),
                ratio_low=float(r_lo), ratio_high=float(r_hi), treated_low=float(t_lo), treated_high=float(t_hi),
                base_low=float(b_lo), base_high=float(b_hi))  # fmt: skip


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


def permutation_test(x: np.ndarray | list, y: np.ndarray | list, method: str = "spearman", reps: int = 100_000,
                     seed: int = 0) -> dict[str, Any]:  # fmt: skip
    """Two-sided permutation p-value of no association: P(|r(x, y_perm)| >= |r(x, y)|) under shuffling y.

    Exact up to :data:`EXACT_MAX_N` points: every one of the n! orderings of ``y`` is evaluated (with
    n = 3 the smallest possible p is 2/6 = 1/3; with n <= 4 no coefficient reaches p < 0.05). Above it,
    ``reps`` orderings drawn by a generator seeded with ``seed``; p = (1 + hits) / (1 + reps) (Phipson &
    Smyth 2010, never 0) with its Monte Carlo standard error ``sqrt(p (1 - p) / reps)``.

    Returns:
        ``dict(rho, p, p_method ("exact" or "monte carlo, N orderings"), p_mc_se (0 when exact), n)``.
    """
    if method not in CORRELATION_METHODS:
        raise ValueError(f"method must be one of {CORRELATION_METHODS}, got {method!r}")
    xa, ya = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
    n = xa.size
    rho = float(_coefficients(xa, ya[None, :], method)[0])
    if not np.isfinite(rho):
        return {"rho": float("nan"), "p": float("nan"), "p_method": "undefined (constant side)", "p_mc_se": 0.0, "n": n}
    tol = 1e-12 * max(1.0, abs(rho))  # equal coefficients of different orderings must count as equal
    if n <= EXACT_MAX_N:
        null = _coefficients(xa, ya[_all_orderings(n)], method)
        return {"rho": rho, "p": float(np.mean(np.abs(null) >= abs(rho) - tol)), "p_method": "exact", "p_mc_se": 0.0,
                "n": n}  # fmt: skip
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    rng = np.random.default_rng(seed)
    hits = 0
    for start in range(0, reps, 4096):
        perm = rng.permuted(np.broadcast_to(ya, (min(4096, reps - start), n)), axis=1)
        hits += int(np.sum(np.abs(_coefficients(xa, perm, method)) >= abs(rho) - tol))
    p = (1 + hits) / (1 + reps)
    return {"rho": rho, "p": float(p), "p_method": f"monte carlo, {reps} orderings", "p_mc_se": float(np.sqrt(p * (1 - p) / reps)),
            "n": n}  # fmt: skip


@lru_cache(maxsize=256)
def critical_value(n: int, method: str = "spearman", alpha: float = 0.05, reps: int = 200_000, seed: int = 0) -> float:
    """The smallest |r| that a two-sided test at level ``alpha`` rejects with ``n`` untied points.

    Spearman and Kendall: from their permutation distribution (exact up to :data:`EXACT_MAX_N`, seeded Monte
    Carlo above), the smallest ``c`` with ``P(|r| >= c) <= alpha``; NaN when no value reaches it (Spearman
    and Kendall at n <= 4 for alpha = 0.05). Pearson: the t-test threshold ``t / sqrt(n - 2 + t^2)`` (the
    classical table, for normal data; the permutation p-value of the table conditions on the data instead).
    Published two-sided 0.05 values: Spearman n = 7: 0.786; Kendall n = 7: 0.714; Pearson n = 7: 0.754.
    """
    if method not in CORRELATION_METHODS:
        raise ValueError(f"method must be one of {CORRELATION_METHODS}, got {method!r}")
    if n < 3:
        raise ValueError(f"need at least 3 points for a critical value, got {n}")
    if method == "pearson":
        t = float(sps.t.ppf(1 - alpha / 2, n - 2))
        return t / float(np.sqrt(n - 2 + t * t))
    base = np.arange(n, dtype=float)
    if n <= EXACT_MAX_N:
        null = np.abs(_coefficients(base, base[_all_orderings(n)], method))
    else:
        rng = np.random.default_rng(seed)
        null = np.abs(_coefficients(base, rng.permuted(np.broadcast_to(base, (reps, n)), axis=1), method))
    values = np.unique(np.round(null, 12))
    tail = np.array([np.mean(null >= v - 1e-12) for v in values])
    ok = values[tail <= alpha]
    return float(ok.min()) if ok.size else float("nan")


def correlation(
    x: np.ndarray | list,
    y: np.ndarray | list,
    method: str = "pearson",
    reps: int = 1000,
    seed: int = 0,
    alpha: float = 0.05,
    perm_reps: int = 100_000,
) -> dict[str, Any]:
    """Correlation of paired samples: permutation p-value, critical value, and an interval where one means something.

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
        |r| at ``alpha`` for n points (:func:`critical_value`); the number of pairs.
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
    test = permutation_test(xa, ya, method, perm_reps, seed)
    out = {"rho": test["rho"], "lo": float("nan"), "hi": float("nan"), "p": test["p"], "p_method": test["p_method"],
           "p_mc_se": test["p_mc_se"], "critical": critical_value(n, method, alpha), "n": int(n)}  # fmt: skip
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
