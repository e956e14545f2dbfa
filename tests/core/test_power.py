"""afa.core.power against independent references: the normal formula at large n, Monte Carlo at small n."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from afa.core import power


def test_large_n_matches_the_normal_formula():
    sd, n = 0.3, 4000
    ref = (sps.norm.ppf(0.975) + sps.norm.ppf(0.8)) * sd / math.sqrt(n)
    assert power.min_detectable_difference(sd, n) == pytest.approx(ref, rel=2e-3)


@pytest.mark.parametrize("n", [6, 15])
def test_small_n_power_matches_simulated_t_tests(n):
    sd = 0.25
    delta = power.min_detectable_difference(sd, n)
    rng = np.random.default_rng(n)
    reps = 40000
    d = rng.normal(delta, sd, size=(reps, n))
    t = d.mean(1) / (d.std(1, ddof=1) / math.sqrt(n))
    rejected = np.mean(np.abs(t) > sps.t.ppf(0.975, n - 1))
    assert rejected == pytest.approx(0.8, abs=4 * math.sqrt(0.8 * 0.2 / reps))
    assert power.paired_power(0.0, sd, n) == pytest.approx(0.05, abs=1e-9)  # the level at no difference


def test_halfwidth_is_the_t_interval():
    d = np.random.default_rng(1).normal(size=9)
    lo, hi = sps.t.interval(0.95, 8, loc=d.mean(), scale=sps.sem(d))
    assert power.interval_halfwidth(d.std(ddof=1), 9) == pytest.approx((hi - lo) / 2)


def test_sd_from_a_bootstrap_interval_recovers_the_spread():
    # a stratified bootstrap of 2 tasks x 6 seeds of normal D with sd 0.2: its interval gives sd back to ~10%
    rng = np.random.default_rng(3)
    m = rng.normal(0, 0.2, size=(6, 2))
    s = math.sqrt(m.var(0, ddof=1).mean())
    idx = rng.integers(0, 6, size=(20000, 6, 2))
    means = m[idx, np.arange(2)].mean((1, 2))
    lo, hi = np.percentile(means, [2.5, 97.5])
    assert power.sd_from_interval(lo, hi, n_tasks=2, n_seeds=6) == pytest.approx(s, rel=0.1)


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="n >= 2"):
        power.min_detectable_difference(0.2, 1)
    with pytest.raises(ValueError, match="sd must be > 0"):
        power.paired_power(0.1, 0.0, 5)
    with pytest.raises(ValueError, match="power must be"):
        power.min_detectable_difference(0.2, 5, power=0.01)


def test_size_study_tool_reads_the_snapshot_and_prints_the_designs():
    import subprocess
    import sys
    from pathlib import Path

    import pandas as pd

    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "tools/size_study.py", "docs/cpu-study", "--designs", "3x5"], cwd=root,
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    df = pd.read_csv(root / "docs/cpu-study/table_success_paired.csv")
    df = df[(df.domain == "ood") & (df.n_pvrs == 1) & ~df.random_init.astype(bool)]
    med = np.median([power.sd_from_interval(r.ci_low, r.ci_high, r.n_tasks, r.n_runs) for r in df.itertuples()])
    assert f"| 3 x 5 | 15 | {100 * power.min_detectable_difference(med, 15):.1f} |" in out
    bad = subprocess.run([sys.executable, "tools/size_study.py", "docs/cpu-study", "--designs", "3by5"], cwd=root,
                         capture_output=True, text=True)  # fmt: skip
    assert bad.returncode == 2 and "TASKSxSEEDS" in bad.stderr
