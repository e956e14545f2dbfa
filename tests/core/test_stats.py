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
    # 40 points: a Monte Carlo permutation test, close to scipy's large-sample p-value
    assert out["p_method"] == "monte carlo, 100000 orderings"
    assert abs(out["p"] - ref.pvalue) < 4 * out["p_mc_se"] + 0.1 * ref.pvalue + 1e-4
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
        stats.correlation([1, 2, 3], [1, 2, 3], method="kendal")
    with pytest.raises(ValueError, match="same length"):
        stats.correlation([1, 2, 3], [1, 2])
    out = stats.correlation([1, 1, 1, 1], [1, 2, 3, 4])
    assert np.isnan(out["rho"])


# --------------------------------------------------------------------------------------------------
# issue 20: statistics that hold at small n
# --------------------------------------------------------------------------------------------------
def test_spearman_n3_exact_p_is_one_third():
    # finding 1: scipy's t-approximation gave p = 0 for rho = 1 at n = 3. By hand: of the 3! = 6 orderings
    # of y, rho = +1 for one and -1 for one, so P(|rho| >= 1) = 2/6.
    out = stats.correlation([1.0, 2.0, 3.0], [10.0, 20.0, 30.0], method="spearman")
    assert out["rho"] == pytest.approx(1.0)
    assert out["p"] == pytest.approx(1 / 3)
    assert out["p_method"] == "exact"


@pytest.mark.parametrize("n", [3, 4])
def test_spearman_never_significant_at_n_le_4(n):
    x = np.arange(n, dtype=float)
    assert stats.correlation(x, x, method="spearman")["p"] >= 2 / 24 > 0.05
    assert np.isnan(stats.critical_value(n, "spearman"))


def test_exact_p_by_hand_enumeration_n4():
    # every ordering of y, coefficient from scipy, counted by a plain loop
    from itertools import permutations

    x = np.array([0.3, 1.1, 2.0, 2.4])
    y = np.array([1.0, 0.5, 3.0, 2.0])
    for method, f in (("pearson", sps.pearsonr), ("spearman", sps.spearmanr), ("kendall", sps.kendalltau)):
        r = f(x, y).statistic
        hits = [abs(f(x, y[list(p)]).statistic) >= abs(r) - 1e-12 for p in permutations(range(4))]
        assert stats.permutation_test(x, y, method)["p"] == pytest.approx(np.mean(hits)), method


@pytest.mark.parametrize("method", ["pearson", "spearman", "kendall"])
def test_exact_p_matches_scipy_permutation_test(method):
    rng = np.random.default_rng(11)
    x, y = rng.normal(size=6), rng.normal(size=6)
    f = {"pearson": sps.pearsonr, "spearman": sps.spearmanr, "kendall": sps.kendalltau}[method]
    # |r| with alternative "greater": scipy's "two-sided" doubles the smaller tail instead
    ref = sps.permutation_test((y,), lambda a: abs(f(x, a).statistic), permutation_type="pairings",
                               n_resamples=np.inf, alternative="greater")  # fmt: skip
    assert stats.permutation_test(x, y, method)["p"] == pytest.approx(ref.pvalue)


def test_monte_carlo_permutation_reports_its_error_and_is_seeded():
    rng = np.random.default_rng(3)
    x = rng.normal(size=12)
    y = 0.5 * x + rng.normal(size=12)
    a = stats.permutation_test(x, y, "spearman", reps=5000, seed=1)
    assert a == stats.permutation_test(x, y, "spearman", reps=5000, seed=1)
    assert a != stats.permutation_test(x, y, "spearman", reps=5000, seed=2)
    assert a["p_method"] == "monte carlo, 5000 orderings"
    assert a["p_mc_se"] == pytest.approx(np.sqrt(a["p"] * (1 - a["p"]) / 5000))
    ref = sps.permutation_test((y,), lambda v: abs(sps.spearmanr(x, v).statistic), permutation_type="pairings",
                               n_resamples=2000, alternative="greater", rng=np.random.default_rng(9)).pvalue  # fmt: skip
    ref_se = np.sqrt(ref * (1 - ref) / 2000)
    assert abs(a["p"] - ref) < 4 * np.hypot(a["p_mc_se"], ref_se) + 1e-3


# Published two-sided alpha = 0.05 critical values (Zar, Biostatistical Analysis, Tables B.17 and B.20;
# Kendall: the standard exact table). Pearson has none that fits its permutation test (issue 32).
@pytest.mark.parametrize(
    "method, table",
    [
        ("spearman", {5: 1.0, 6: 0.886, 7: 0.786, 8: 0.738, 9: 0.700}),
        ("kendall", {5: 1.0, 6: 0.867, 7: 0.714, 8: 0.643, 9: 0.556}),
    ],
)
def test_critical_values_match_published_tables(method, table):
    for n, c in table.items():
        assert stats.critical_value(n, method) == pytest.approx(c, abs=5e-4), (method, n)


def test_spearman_critical_by_hand_enumeration_n7():
    # the smallest |rho| whose exact two-sided tail is <= 0.05, counted over all 5040 orderings
    from itertools import permutations

    # rho = 1 - 6 sum d^2 / (n (n^2 - 1)) for untied ranks, over all 5040 orderings
    base = np.arange(7)
    rhos = np.array([1 - 6 * np.sum((base - np.array(p)) ** 2) / (7 * 48) for p in permutations(range(7))])
    cands = sorted({round(abs(r), 10) for r in rhos})
    crit = min(c for c in cands if np.mean(np.abs(rhos) >= c - 1e-9) <= 0.05)
    assert stats.critical_value(7, "spearman") == pytest.approx(crit)
    assert crit == pytest.approx(0.786, abs=5e-4)


def test_spearman_critical_above_exact_range_is_monte_carlo_close_to_table():
    assert stats.critical_value(10, "spearman") == pytest.approx(0.648, abs=0.013)
    assert stats.critical_value(12, "spearman") == pytest.approx(0.587, abs=0.013)


def test_no_correlation_interval_below_six_points():
    # finding 2: the pair bootstrap of 3 points gave Pearson 0.74 with CI [0.74, 1.00] while p = 0.47.
    x, y = [0.1, 0.5, 0.9], [0.2, 0.9, 0.6]
    out = stats.correlation(x, y, "pearson")
    assert np.isnan(out["lo"]) and np.isnan(out["hi"])
    assert out["ci_method"].startswith("none: n = 3 < 6")
    out6 = stats.correlation(np.arange(6.0), [0.0, 2.0, 1.0, 3.0, 5.0, 4.0], "spearman")
    assert out6["ci_method"] == stats.CORRELATION_CI_METHOD
    assert out6["lo"] <= out6["rho"] <= out6["hi"]


def test_task_iqm_is_per_task_then_averaged():
    # finding 4: the pooled IQM trims whole tasks. Two tasks always fail, one always succeeds (4 seeds):
    # pooled, trimming 3 of the 8 zeros and 3 of the 4 ones leaves 5 zeros and 1 one (1/6); per task,
    # averaged across tasks (the paper's), it is (0 + 0 + 1) / 3.
    m = np.array([[0.0, 0.0, 1.0]] * 4)
    per_task = np.mean([sps.trim_mean(m[:, j], 0.25) for j in range(3)])
    assert stats.task_iqm(m) == pytest.approx(per_task) == pytest.approx(1 / 3)
    assert stats.iqm(m) == pytest.approx(1 / 6)
    m = m + np.linspace(0, 0.1, 4)[:, None] * [1, 2, -1]
    lo, hi = stats.stratified_bootstrap_ci(m, stat=stats.task_iqm, reps=300, seed=0)
    ref = stats.stratified_bootstrap_ci(m, stat=lambda a: stats.task_iqm(a) + 0.0, reps=300, seed=0)  # unvectorised
    assert (lo, hi) == pytest.approx(ref)


def test_degenerate_interval_is_flagged():
    # finding 2: two seeds that agree give [25.0, 25.0]; it must say so, not read as certainty.
    m = np.full((2, 3), 0.25)
    lo, hi = stats.stratified_bootstrap_ci(m, reps=200, seed=0)
    assert lo == hi == 0.25
    flag = stats.interval_flag(2, lo, hi)
    assert "degenerate" in flag and "2 seeds" in flag
    assert stats.interval_flag(5, 0.2, 0.4) == ""


def test_paired_bootstrap_with_task_iqm_uses_the_same_draws():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(size=(5, 4)), rng.uniform(size=(5, 4))
    r_mean = stats.paired_bootstrap([a], [b], reps=400, seed=2)
    r_iqm = stats.paired_bootstrap([a], [b], reps=400, seed=2, stat=stats.task_iqm)
    assert r_iqm["treated"] == pytest.approx(stats.task_iqm(a))
    assert r_iqm["diff"] == pytest.approx(stats.task_iqm(a) - stats.task_iqm(b))
    assert r_mean["treated"] == pytest.approx(a.mean())
    # same draws: with identical sides both statistics give a zero-width difference interval
    same = stats.paired_bootstrap([a], [a], reps=100, seed=2, stat=stats.task_iqm)
    assert same["ci_low"] == same["ci_high"] == 0.0


# --------------------------------------------------------------------------------------------------
# issue 32: one draw of seeds shared by the PVRs and poolings of an average; critical values of the test
# --------------------------------------------------------------------------------------------------
def _shared_effect_blocks(rng, n_seeds, n_tasks, k_blocks, effect=0.3, noise=0.05):
    """k (seeds x tasks) blocks whose rows share a seed effect (the same layouts, scenes and noise per seed)."""
    seed_effect = effect * rng.normal(size=(n_seeds, 1))
    return [0.5 + seed_effect + noise * rng.normal(size=(n_seeds, n_tasks)) for _ in range(k_blocks)]


def test_shared_draws_match_the_brute_force_bootstrap():
    """4 seeds, 1 task, 2 PVRs: the exact bootstrap distribution of the mean over PVRs of task_iqm, over all
    4^4 equally likely draws of seeds applied to both PVRs, against 40,000 Monte Carlo replicates; the old
    independent draws per PVR (all 4^4 x 4^4 pairs of draws) give a narrower distribution."""
    from itertools import product

    rng = np.random.default_rng(5)
    blocks = _shared_effect_blocks(rng, 4, 1, 2)
    draws = np.array(list(product(range(4), repeat=4)))  # (256, 4): every resample of 4 seeds

    def block_stat(m, rows):  # task_iqm of the resampled column, by hand: sort, drop 1 each side, mean
        v = np.sort(m[rows, 0], axis=-1)
        return v[..., 1:-1].mean(axis=-1)

    per_block = [block_stat(m, draws) for m in blocks]  # (256,) each
    exact_shared = (per_block[0] + per_block[1]) / 2
    exact_indep = ((per_block[0][:, None] + per_block[1][None, :]) / 2).ravel()
    idx = stats.shared_seed_draws(4, 1, reps=40_000, seed=1)
    mc = stats.block_replicates(blocks, idx, stats.task_iqm)
    assert mc.var() == pytest.approx(exact_shared.var(), rel=0.04)
    assert exact_shared.var() > 1.6 * exact_indep.var()  # the shared seed effect does not average out
    q = [2.5, 97.5]
    w_exact = np.diff(np.percentile(exact_shared, q))[0]
    assert np.diff(np.percentile(mc, q))[0] == pytest.approx(w_exact, rel=0.05)
    assert np.diff(np.percentile(exact_indep, q))[0] < 0.8 * w_exact


def test_shared_draws_variance_of_the_mean_is_the_analytical_one():
    """For the mean, the bootstrap variance with one draw for all K blocks is sum_t var0(mean over blocks)_t /
    (n T^2) (var0: population variance over the seeds); independent draws give the mean of the blocks' own
    variances over K instead. The issue's case: a shared seed effect, intervals too narrow when drawn apart."""
    rng = np.random.default_rng(2)
    n, t, k = 5, 3, 4
    blocks = _shared_effect_blocks(rng, n, t, k)
    mc = stats.block_replicates(blocks, stats.shared_seed_draws(n, t, reps=40_000, seed=3), stats.mean_score)
    ybar = np.mean(blocks, axis=0)  # (n, t)
    shared = ybar.var(axis=0).sum() / (n * t * t)
    indep = np.mean([m.var(axis=0).sum() for m in blocks]) / (n * t * t * k)
    assert mc.var() == pytest.approx(shared, rel=0.04)
    assert shared > 2 * indep
    # paired_bootstrap uses that one draw for every block of both sides: its interval is the shared one
    r = stats.paired_bootstrap(blocks, [m - 0.1 for m in blocks], reps=4000, seed=0)
    assert r["ci_low"] == pytest.approx(0.1) and r["ci_high"] == pytest.approx(0.1)  # the pairing holds
    width = r["treated_high"] - r["treated_low"]
    assert width == pytest.approx(2 * 1.96 * np.sqrt(shared), rel=0.15)


def test_paired_bootstrap_refuses_blocks_of_other_seeds_or_tasks():
    a = np.zeros((3, 2))
    with pytest.raises(ValueError, match=r"differ in shape.*same seeds of the same tasks"):
        stats.paired_bootstrap([a, np.zeros((4, 2))], [a, np.zeros((4, 2))])
    with pytest.raises(ValueError, match=r"\(4, 2\).*\(3, 2\)"):
        stats.block_replicates([np.zeros((4, 2))], stats.shared_seed_draws(3, 2, 10, 0))


def test_a_single_block_keeps_its_draws():
    # one PVR: the shared draw is the draw the single-matrix bootstrap makes with the same seed
    m = np.random.default_rng(4).uniform(size=(5, 3))
    r = stats.paired_bootstrap([m], [m], reps=700, seed=9, stat=stats.task_iqm)
    assert (r["treated_low"], r["treated_high"]) == pytest.approx(
        stats.stratified_bootstrap_ci(m, stat=stats.task_iqm, reps=700, seed=9))


def test_pearson_critical_comes_from_its_permutation_test():
    """The critical |r| of the p-value's own test, brute-forced over every ordering with scipy: at n = 3 no
    ordering reaches p < 0.05 (the smallest p is 1/3), so none is given; the t-table's 0.997 is refused."""
    from itertools import permutations

    with pytest.raises(ValueError, match="depends on the data"):
        stats.critical_value(3, "pearson")
    assert np.isnan(stats.correlation([0.1, 0.5, 0.9], [0.2, 0.9, 0.6], "pearson")["critical"])
    assert np.isnan(stats.permutation_test(np.arange(4.0), np.arange(4.0), "pearson")["critical"])
    rng = np.random.default_rng(8)
    for n in (6, 7):
        x, y = rng.normal(size=n), rng.normal(size=n)
        rs = np.array([abs(sps.pearsonr(x, y[list(p)]).statistic) for p in permutations(range(n))])
        cands = np.unique(np.round(rs, 10))
        crit = min(c for c in cands if np.mean(rs >= c - 1e-9) <= 0.05)
        out = stats.permutation_test(x, y, "pearson")
        assert out["critical"] == pytest.approx(crit, abs=1e-9)
        # the same test: an ordering is significant exactly when its |r| reaches the critical value
        for p in list(permutations(range(n)))[::97]:
            r = stats.permutation_test(x, y[list(p)], "pearson")
            assert (r["p"] <= 0.05) == (abs(r["rho"]) >= out["critical"] - 1e-12)


def test_monte_carlo_critical_is_consistent_with_its_p():
    rng = np.random.default_rng(6)
    x = rng.normal(size=12)
    y = 0.7 * x + rng.normal(size=12)
    out = stats.permutation_test(x, y, "pearson", reps=20_000, seed=3)
    assert np.isfinite(out["critical"]) and 0.4 < out["critical"] < 0.75  # the t-table gives 0.576
    assert (out["p"] <= 0.05) == (abs(out["rho"]) >= out["critical"])


def test_sign_flip_pvalue_equals_brute_force_enumeration():
    import itertools

    from afa.core.stats import sign_flip_pvalue

    rng = np.random.default_rng(3)
    for n in (1, 4, 9):
        d = rng.choice([-1.0, -0.5, 0.0, 0.5, 1.0], size=n)
        obs = abs(d.sum())
        flips = [abs(np.dot(s, np.abs(d))) >= obs - 1e-12 for s in itertools.product((-1, 1), repeat=n)]
        assert sign_flip_pvalue(d) == pytest.approx(np.mean(flips), abs=1e-12)
    assert sign_flip_pvalue(np.ones(10)) == pytest.approx(2 / 2**10)  # all ten pairs favour one side
    assert sign_flip_pvalue(np.zeros(5)) == 1.0
    with pytest.raises(ValueError, match="multiples"):
        sign_flip_pvalue([0.3])


def test_one_seed_threshold_for_flags_and_the_statistics_page():
    # issue 42: the small-n flag and docs/statistics.md agree: a difference needs MIN_SEEDS = 5 seeds per task,
    # so every interval from 1-4 seeds is flagged and one from 5 is not.
    assert stats.MIN_SEEDS == 5 and stats.FEW_SEEDS == stats.MIN_SEEDS - 1
    assert all("too few" in stats.interval_flag(n, 0.2, 0.4) for n in range(1, stats.MIN_SEEDS))
    assert stats.interval_flag(stats.MIN_SEEDS, 0.2, 0.4) == ""
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / "docs" / "statistics.md").read_text()
    assert f"<= {stats.FEW_SEEDS} seeds per task" in page and f"`MIN_SEEDS` = {stats.MIN_SEEDS}" in page
