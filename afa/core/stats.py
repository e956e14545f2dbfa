"""Aggregate statistics for the study: IQM, stratified-bootstrap intervals, paired differences, correlations.

Conventions follow rliable (Agarwal et al., 2021): a score matrix is (runs x tasks) and the stratified
bootstrap resamples runs with replacement independently within each task (column). An average over several
matrices (PVRs, the two poolings of a paired difference) applies one draw of seeds per task to all of them
(:func:`shared_seed_draws`): runs of one seed share layouts, scenes and action noise. Two IQMs: ``task_iqm``,
the paper's ("IQM success rate ... averaged across tasks": the 25%-trimmed mean over the runs of each task,
then the mean over tasks) and ``iqm``, rliable's pooled IQM over every entry of the matrix (which can trim
whole easy or hard tasks). Correlation p-values are exact permutation p-values up to ``EXACT_MAX_N`` points
and a seeded Monte Carlo permutation test (with its standard error) above, with critical values from the same
test (``afa.core.correlation``, re-exported here). Unlike rliable, which draws from the global ``np.random``
state whatever ``random_state`` says, every function here owns a ``np.random.Generator`` built from its
``seed`` argument, so the same call always gives the same interval.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats as sps

from afa.core.correlation import (
    CORRELATION_CI_METHOD,
    CORRELATION_METHODS,
    EXACT_MAX_N,
    MIN_CI_POINTS,
    correlation,
    critical_value,
    permutation_test,
)

__all__ = ["sign_flip_pvalue", "iqm", "task_iqm", "mean_score", "stratified_bootstrap_ci", "interval_flag", "paired_bootstrap",
           "shared_seed_draws", "block_replicates", "FEW_SEEDS", "MIN_SEEDS",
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


#: The fewest seeds per task an interval (and a difference read from one) needs: ``docs/statistics.md``.
MIN_SEEDS = 5
#: An interval from this many seeds per task or fewer is flagged (:func:`interval_flag`): MIN_SEEDS - 1.
FEW_SEEDS = MIN_SEEDS - 1


def interval_flag(n_runs: int, lo: float, hi: float) -> str:
    """Why a bootstrap interval must not be read as certainty ("" when nothing to say).

    The one flagging rule of the project: every interval a table, figure or text prints goes through it
    (``afa.report.common.ci_cell`` does for the tables). ``degenerate``: every resample gave the same value
    (``lo == hi``: all runs of every task agree, or one run); ``few seeds``: with ``n_runs <=``
    :data:`FEW_SEEDS` (below :data:`MIN_SEEDS`) the percentile interval takes only a handful of values and
    understates the spread (3 runs give 10 distinct resamples per task, 4 give 35).
    """
    flags = []
    if np.isfinite(lo) and np.isfinite(hi) and hi - lo <= 1e-12:
        flags.append("degenerate: all resamples equal")
    if n_runs <= FEW_SEEDS:
        flags.append(f"{n_runs} seed{'s' if n_runs != 1 else ''}: too few for a bootstrap interval")
    return "; ".join(flags)


def shared_seed_draws(n_runs: int, n_tasks: int, reps: int, seed: int) -> np.ndarray:
    """The run indices of ``reps`` stratified-bootstrap replicates, (reps, n_runs, n_tasks).

    Per replicate and task, ``n_runs`` seed slots drawn with replacement. Applied to every block of an
    average (every PVR, every pooling of a paired difference) at once: one draw of seeds per task, so a seed
    that is resampled twice is resampled twice in every block, as the runs of one seed share its layouts,
    scenes and action noise across PVRs and poolings.
    """
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    return np.random.default_rng(seed).integers(0, n_runs, size=(reps, n_runs, n_tasks))


def block_replicates(blocks: Sequence[np.ndarray], idx: np.ndarray, stat: Stat = mean_score) -> np.ndarray:
    """The mean over ``blocks`` of each block's ``stat``, on each replicate of ``idx`` (:func:`shared_seed_draws`).

    Every block is a (seeds x tasks) matrix with the same seed in the same row and the same task in the same
    column (the caller aligns them by label); the same row indices are applied to all. Returns (reps,).
    """
    reps, n_runs, n_tasks = idx.shape
    cols = np.arange(n_tasks)[None, None, :]
    out = np.zeros(reps)
    for m in blocks:
        if m.shape != (n_runs, n_tasks):
            raise ValueError(f"a block is {m.shape} but the draws are for ({n_runs}, {n_tasks}) (seeds, tasks): "
                             "the blocks of one average must hold the same seeds of the same tasks")  # fmt: skip
        for start in range(0, reps, _BLOCK):
            out[start : start + _BLOCK] += _batched_stat(stat, m[idx[start : start + _BLOCK], cols])
    return out / len(blocks)


def paired_bootstrap(
    treated: Sequence[np.ndarray], baseline: Sequence[np.ndarray], reps: int = 2000, seed: int = 0,
    alpha: float = 0.05, stat: Stat = mean_score,
) -> dict[str, float]:  # fmt: skip
    """Two policies' ``stat`` averaged over blocks, their paired difference and ratio, with intervals.

    Each block is one PVR's (seeds x tasks) success matrix of the treated and the baseline pooling; every
    block holds the same seeds of the same tasks, row for row and column for column (align them by
    label first: ``afa.report.comparisons`` does). The statistic of a side is the mean over blocks of each
    block's ``stat`` (``mean_score``, default, or ``task_iqm`` / ``iqm``; every PVR weighs the same). Each
    replicate draws the seeds of each task once (:func:`shared_seed_draws`) and applies that **one** draw to
    every block of both sides: it keeps the pairing between the poolings and the seeds shared across PVRs
    (independent draws per PVR would average the seed effect away and give too narrow an interval). The
    draws do not depend on ``stat``, so two calls with one seed and two statistics see the same resamples.

    Returns:
        ``dict(treated, baseline, diff, ci_low, ci_high, ratio, ratio_low, ratio_high, base_low,
        base_high, treated_low, treated_high)``; the ratio is NaN where the baseline's value is 0 (replicates
        with a zero baseline are left out of its interval).

    Raises:
        ValueError: no blocks, a different number of treated and baseline blocks, or blocks of different shapes.
    """
    if len(treated) != len(baseline) or not treated:
        raise ValueError("paired_bootstrap needs one baseline matrix per treated matrix, at least one")
    ts = [as_score_matrix(a) for a in treated]
    bs = [as_score_matrix(b) for b in baseline]
    shapes = sorted({m.shape for m in ts + bs})
    if len(shapes) != 1:
        raise ValueError(f"paired matrices differ in shape: {shapes}; every block must hold the same seeds of the "
                         "same tasks (join the runs on their (task, seed) labels first)")  # fmt: skip
    n_runs, n_tasks = shapes[0]
    idx = shared_seed_draws(n_runs, n_tasks, reps, seed)
    t_reps, b_reps = block_replicates(ts, idx, stat), block_replicates(bs, idx, stat)
    t_hat = float(np.mean([stat(a) for a in ts]))
    b_hat = float(np.mean([stat(b) for b in bs]))
    q = [100 * alpha / 2, 100 * (1 - alpha / 2)]
    d_lo, d_hi = np.percentile(t_reps - b_reps, q)
    ok = b_reps > 0
    r_lo, r_hi = np.percentile(t_reps[ok] / b_reps[ok], q) if ok.any() else (np.nan, np.nan)
    t_lo, t_hi = np.percentile(t_reps, q)
    b_lo, b_hi = np.percentile(b_reps, q)
    return dict(treated=t_hat, baseline=b_hat, diff=t_hat - b_hat, ci_low=float(d_lo),
                ci_high=float(d_hi), ratio=t_hat / b_hat if b_hat > 0 else float("nan"),
                ratio_low=float(r_lo), ratio_high=float(r_hi), treated_low=float(t_lo), treated_high=float(t_hi),
                base_low=float(b_lo), base_high=float(b_hi))  # fmt: skip


def sign_flip_pvalue(diffs: np.ndarray | Sequence[float], unit: float = 0.5) -> float:
    """Exact two-sided p-value of paired differences under the sign-flip (randomisation) test.

    Under the null that the two paired policies are exchangeable, each pair's difference is as likely
    ``+d`` as ``-d``; the p-value is the share of all 2^n sign assignments whose sum is at least as far
    from 0 as the observed one. Differences must be integer multiples of ``unit`` (the twin's scores are
    0, 0.5, 1: differences in halves), which makes the null distribution of the sum a convolution over
    integers, exact for any n (2^60 assignments at n = 60 are never enumerated).
    """
    d = np.asarray(diffs, np.float64).ravel()
    k = np.rint(np.abs(d) / unit)
    if not np.allclose(k * unit, np.abs(d), atol=1e-9):
        raise ValueError(f"sign_flip_pvalue: differences must be multiples of unit={unit}, got {d[:8]}")
    k = k.astype(np.int64)
    total = int(k.sum())
    dist = np.zeros(2 * total + 1)
    dist[total] = 1.0  # index = sum + total
    for m in k[k > 0]:
        new = np.zeros_like(dist)
        new[m:] += 0.5 * dist[:-m]
        new[:-m] += 0.5 * dist[m:]
        dist = new
    obs = abs(int(np.rint(d.sum() / unit)))
    sums = np.arange(-total, total + 1)
    return float(min(1.0, dist[np.abs(sums) >= obs].sum()))

