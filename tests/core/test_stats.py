"""afa.core.stats against independent computations: rliable, scipy and hand-worked small cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from afa.core import stats


def test_iqm_hand_worked():
    # 8 entries: trimming 25% drops the 2 lowest (0, 1) and 2 highest (10, 100) -> mean(2, 3, 4, 5)
    m = np.array([[0, 2, 4, 10], [1, 3, 5, 100]], dtype=float)
    assert stats.iqm(m) == pytest.approx(3.5)


def test_iqm_matches_rliable():
    from rliable import metrics

    rng = np.random.default_rng(1)
    m = rng.uniform(size=(5, 10))
    assert stats.iqm(m) == pytest.approx(metrics.aggregate_iqm(m))


def test_bootstrap_tiny_matrix_by_enumeration():
    # 2 runs x 2 tasks: each replicate picks, per task, 2 runs with replacement -> 4 x 4 equally
    # likely resampled matrices. Compare the bootstrap distribution of the mean with the exact one.
    m = np.array([[0.0, 1.0], [1.0, 1.0]])
    exact = []
    for a in [(0, 0), (0, 1), (1, 0), (1, 1)]:
        for b in [(0, 0), (0, 1), (1, 0), (1, 1)]:
            exact.append(np.mean([m[a[0], 0], m[a[1], 0], m[b[0], 1], m[b[1], 1]]))
    exact = np.array(exact)  # task 1 is constant: values are 0.5, 0.75, 1.0 with p = 1/4, 1/2, 1/4
    lo, hi = stats.stratified_bootstrap_ci(m, stat=stats.mean_score, reps=4000, seed=0)
    assert (lo, hi) == (pytest.approx(np.percentile(exact, 2.5)), pytest.approx(np.percentile(exact, 97.5)))
    assert (lo, hi) == (0.5, 1.0)


def test_bootstrap_is_stratified():
    # A task whose runs all agree contributes no variance: only the first task's runs are resampled.
    m = np.array([[0.0, 0.3], [1.0, 0.3], [0.0, 0.3], [1.0, 0.3]])
    lo, hi = stats.stratified_bootstrap_ci(m, stat=stats.mean_score, reps=2000, seed=3)
    # column 0's bootstrap mean ranges in [0, 1], so the overall mean stays in [0.15, 0.65]
    assert 0.15 <= lo <= hi <= 0.65


def test_bootstrap_reproducible_and_seed_dependent():
    rng = np.random.default_rng(0)
    m = rng.uniform(size=(5, 4))
    a = stats.stratified_bootstrap_ci(m, reps=500, seed=7)
    b = stats.stratified_bootstrap_ci(m, reps=500, seed=7)
    c = stats.stratified_bootstrap_ci(m, reps=500, seed=8)
    assert a == b
    assert a != c
    assert a[0] <= stats.iqm(m) <= a[1]


def test_bootstrap_matches_rliable():
    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(2)
    m = rng.binomial(10, rng.uniform(0.1, 0.9, size=6), size=(5, 6)) / 10.0  # success rates, 5 seeds x 6 tasks
    np.random.seed(0)  # rliable's bootstrap draws from the global state
    point, intervals = rly.get_interval_estimates(
        {"m": m}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=8000
    )
    lo_ref, hi_ref = intervals["m"][:, 0]
    lo, hi = stats.stratified_bootstrap_ci(m, reps=8000, seed=0)
    assert point["m"][0] == pytest.approx(stats.iqm(m))
    assert lo == pytest.approx(lo_ref, abs=0.015)
    assert hi == pytest.approx(hi_ref, abs=0.015)


def test_bootstrap_custom_stat_and_validation():
    m = np.arange(12, dtype=float).reshape(4, 3)
    lo, hi = stats.stratified_bootstrap_ci(m, stat=lambda x: float(np.median(x)), reps=200, seed=0)
    assert lo <= np.median(m) <= hi
    with pytest.raises(ValueError, match="NaN"):
        stats.stratified_bootstrap_ci([[np.nan, 1.0]])
    with pytest.raises(ValueError, match="reps"):
        stats.stratified_bootstrap_ci(m, reps=0)


@pytest.mark.parametrize("method", ["pearson", "spearman"])
def test_correlation_matches_scipy(method):
    rng = np.random.default_rng(4)
    x = rng.normal(size=40)
    y = 0.6 * x + rng.normal(size=40)
    out = stats.correlation(x, y, method=method, reps=2000, seed=0)
    ref = sps.pearsonr(x, y) if method == "pearson" else sps.spearmanr(x, y)
    assert out["rho"] == pytest.approx(ref.statistic)
    assert out["p"] == pytest.approx(ref.pvalue)
    assert out["lo"] < out["rho"] < out["hi"]
    assert out["n"] == 40
    # independent bootstrap with a loop over replicates and scipy's coefficient
    g = np.random.default_rng(0)
    idx = g.integers(0, 40, size=(2000, 40))
    f = sps.pearsonr if method == "pearson" else sps.spearmanr
    boot = np.array([f(x[i], y[i]).statistic for i in idx])
    assert out["lo"] == pytest.approx(np.percentile(boot, 2.5))
    assert out["hi"] == pytest.approx(np.percentile(boot, 97.5))
    assert stats.correlation(x, y, method=method, reps=300, seed=5) == stats.correlation(
        x, y, method=method, reps=300, seed=5
    )


def test_correlation_bad_input():
    with pytest.raises(ValueError, match="method"):
        stats.correlation([1, 2, 3], [1, 2, 3], method="kendall")
    with pytest.raises(ValueError, match="same length"):
        stats.correlation([1, 2, 3], [1, 2])
    out = stats.correlation([1, 1, 1, 1], [1, 2, 3, 4])
    assert np.isnan(out["rho"])
