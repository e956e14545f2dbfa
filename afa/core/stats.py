"""Aggregate statistics for the study: IQM, stratified-bootstrap intervals, paired differences, correlations.

Conventions follow rliable (Agarwal et al., 2021): a score matrix is (runs x tasks), the IQM is the
25%-trimmed mean over all of its entries, and the stratified bootstrap resamples runs with replacement
independently within each task (column). Unlike rliable, which draws from the global ``np.random``
state whatever ``random_state`` says, every function here owns a ``np.random.Generator`` built from its
``seed`` argument, so the same call always gives the same interval.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats as sps

__all__ = ["iqm", "mean_score", "stratified_bootstrap_ci", "paired_bootstrap", "correlation", "as_score_matrix"]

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


def mean_score(scores: np.ndarray | list) -> float:
    """Plain mean over all entries (for comparison with papers that report means)."""
    return float(np.mean(np.asarray(scores, dtype=float)))


def _batched_stat(stat: Stat, batch: np.ndarray) -> np.ndarray:
    """Evaluate ``stat`` on each (runs, tasks) matrix of ``batch`` (B, runs, tasks) -> (B,)."""
    flat = batch.reshape(batch.shape[0], -1)
    if stat is iqm:
        return sps.trim_mean(flat, 0.25, axis=1)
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


def paired_bootstrap(
    treated: Sequence[np.ndarray], baseline: Sequence[np.ndarray], reps: int = 2000, seed: int = 0,
    alpha: float = 0.05,
) -> dict[str, float]:  # fmt: skip
    """Mean success of two policies, their paired difference and ratio, with stratified-bootstrap intervals.

    Each block is one PVR's (seeds x tasks) success matrix of the treated and the baseline pooling, the
    same (seed, task) in the same cell. The statistic of a side is the mean over blocks of each block's
    mean (every PVR weighs the same). Each replicate resamples the seeds of each (block, task) with
    replacement and applies the **same** draw to both sides, which keeps the pairing.

    Returns:
        ``dict(treated, baseline, diff, ci_low, ci_high, ratio, ratio_low, ratio_high, base_low,
        base_high, treated_low, treated_high)``; the ratio is NaN where the baseline's mean is 0 (replicates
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
        t_reps += a[idx, cols].mean(axis=(1, 2))
        b_reps += b[idx, cols].mean(axis=(1, 2))
        t_hat += a.mean()
        b_hat += b.mean()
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


def correlation(
    x: np.ndarray | list,
    y: np.ndarray | list,
    method: str = "pearson",
    reps: int = 1000,
    seed: int = 0,
    alpha: float = 0.05,
) -> dict[str, float]:
    """Correlation of paired samples with a bootstrap interval over the pairs.

    Args:
        x, y: paired 1-D samples of equal length (>= 3).
        method: ``"pearson"`` or ``"spearman"``.
        reps: bootstrap replicates (pairs resampled with replacement).
        seed: seed of the generator that draws the replicates.
        alpha: 1 - coverage of the percentile interval.

    Returns:
        ``dict(rho, lo, hi, p, n)``: the coefficient, its percentile interval, scipy's two-sided p-value
        for no correlation, and the number of pairs. Replicates with a constant side (undefined
        coefficient) are left out of the interval; if every one is, ``lo`` and ``hi`` are NaN.
    """
    if method not in ("pearson", "spearman"):
        raise ValueError(f"method must be 'pearson' or 'spearman', got {method!r}")
    xa = np.asarray(x, dtype=float).ravel()
    ya = np.asarray(y, dtype=float).ravel()
    if xa.shape != ya.shape:
        raise ValueError(f"x and y must have the same length, got {xa.size} and {ya.size}")
    n = xa.size
    if n < 3:
        raise ValueError(f"need at least 3 pairs for a correlation, got {n}")
    if not (np.isfinite(xa).all() and np.isfinite(ya).all()):
        raise ValueError("x and y must be finite")

    if np.ptp(xa) == 0 or np.ptp(ya) == 0:
        rho, p = float("nan"), float("nan")
    elif method == "pearson":
        res = sps.pearsonr(xa, ya)
        rho, p = float(res.statistic), float(res.pvalue)
    else:
        res = sps.spearmanr(xa, ya)
        rho, p = float(res.statistic), float(res.pvalue)

    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(reps, n))
    bx, by = xa[idx], ya[idx]  # (reps, n)
    if method == "spearman":
        bx = sps.rankdata(bx, axis=1)
        by = sps.rankdata(by, axis=1)
    bx = bx - bx.mean(axis=1, keepdims=True)
    by = by - by.mean(axis=1, keepdims=True)
    denom = np.sqrt((bx * bx).sum(axis=1) * (by * by).sum(axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        boot = (bx * by).sum(axis=1) / denom
    boot = boot[np.isfinite(boot)]
    if boot.size:
        lo, hi = np.percentile(boot, [100 * alpha / 2, 100 * (1 - alpha / 2)])
    else:
        lo = hi = float("nan")
    return {"rho": rho, "lo": float(lo), "hi": float(hi), "p": p, "n": int(n)}
