"""How large a paired difference a study of n runs can detect: sizing a study from its own variance.

The quantity of the paper's claim is the paired difference per run (task, seed), ``D = success(AFA) -
success(baseline)``, averaged over the runs. With ``n`` runs whose ``D`` has standard deviation ``sd``, a
two-sided test at level ``alpha`` on the mean of ``D`` (the one-sample t-test; the report's stratified
bootstrap behaves like it at these n) detects a true mean difference ``delta`` with probability

    power(delta) = P(|T| > t_{1-alpha/2, n-1}),   T ~ noncentral t(df = n - 1, nc = delta sqrt(n) / sd),

computed exactly with ``scipy.stats.nct``. :func:`min_detectable_difference` inverts it; at large n it tends to
the normal formula ``(z_{1-alpha/2} + z_power) sd / sqrt(n)``. :func:`sd_from_interval` reads ``sd`` back from a
stratified-bootstrap interval of ``T`` tasks x ``n_seeds`` seeds (the percentile bootstrap's variance is
``(n_seeds - 1) / n_seeds`` of the plug-in one).
"""

from __future__ import annotations

import math

from scipy import optimize
from scipy import stats as sps

__all__ = ["paired_power", "min_detectable_difference", "interval_halfwidth", "sd_from_interval"]


def _check(sd: float, n: int, alpha: float) -> None:
    if n < 2:
        raise ValueError(f"a paired test needs n >= 2 runs, got {n}")
    if not sd > 0:
        raise ValueError(f"sd must be > 0, got {sd}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")


def paired_power(delta: float, sd: float, n: int, alpha: float = 0.05) -> float:
    """Probability that the two-sided t-test at ``alpha`` on ``n`` paired differences rejects 0."""
    _check(sd, n, alpha)
    df = n - 1
    crit = sps.t.ppf(1 - alpha / 2, df)
    nc = float(delta) * math.sqrt(n) / sd
    p = float(sps.nct.sf(crit, df, nc) + sps.nct.cdf(-crit, df, nc))
    if not math.isfinite(p):  # scipy's nct is NaN far in its tail (nc >~ 20): there T ~ N(nc, 1) to 1e-3
        p = float(sps.norm.sf(crit - nc) + sps.norm.cdf(-crit - nc))
    return min(1.0, p)


def min_detectable_difference(sd: float, n: int, alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest true mean difference detected with probability ``power`` (same units as ``sd``)."""
    _check(sd, n, alpha)
    if not alpha < power < 1.0:
        raise ValueError(f"power must be in (alpha, 1), got {power}")
    hi = sd
    while paired_power(hi, sd, n, alpha) < power:
        hi *= 2
    return float(optimize.brentq(lambda d: paired_power(d, sd, n, alpha) - power, 0.0, hi, xtol=1e-10 * sd))


def interval_halfwidth(sd: float, n: int, alpha: float = 0.05) -> float:
    """Half the width of the t interval of the mean of ``n`` differences: t_{1-alpha/2, n-1} sd / sqrt(n)."""
    _check(sd, n, alpha)
    return float(sps.t.ppf(1 - alpha / 2, n - 1) * sd / math.sqrt(n))


def sd_from_interval(lo: float, hi: float, n_tasks: int, n_seeds: int, alpha: float = 0.05) -> float:
    """The per-run sd of D implied by a stratified-bootstrap percentile interval of the mean over tasks.

    The bootstrap's variance of the mean is ``(n_seeds - 1) / n_seeds * s^2 / (n_tasks * n_seeds)`` for a
    pooled within-task variance ``s^2``; its percentile interval is about ``2 z_{1-alpha/2}`` of its sd wide.
    """
    if n_tasks < 1 or n_seeds < 2:
        raise ValueError(f"need n_tasks >= 1 and n_seeds >= 2, got {n_tasks}, {n_seeds}")
    if not hi >= lo:
        raise ValueError(f"need hi >= lo, got [{lo}, {hi}]")
    z = sps.norm.ppf(1 - alpha / 2)
    sd_mean = (hi - lo) / (2 * z)
    return float(sd_mean * math.sqrt(n_tasks * n_seeds * n_seeds / (n_seeds - 1)))
