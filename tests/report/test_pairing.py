"""Paired comparisons and averages over PVRs join runs on their (PVR, task, seed) labels (issue 32)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from afa.core import stats
from afa.report.comparisons import MEAN_PVRS, aligned_blocks, average_rows, paired_rows

TASKS = ["button-press-wall-v3", "drawer-open-v3"]
SEEDS = [0, 1, 2, 3]
REAL = ["efficientnet_lite0", "efficientnet_lite1"]


def _frames(rng, pvrs=REAL, poolings=("global", "afa")):
    """(pvr, pooling) -> success (index seed, columns task), with a seed effect shared by every PVR and pooling."""
    effect = rng.normal(scale=0.2, size=len(SEEDS))
    out = {}
    for p in pvrs:
        for q in poolings:
            m = np.clip(0.5 + effect[:, None] + 0.1 * rng.normal(size=(len(SEEDS), len(TASKS))), 0, 1)
            out[(p, q)] = pd.DataFrame(m, index=SEEDS, columns=TASKS)
    return out


def _paired(mats, pvrs=REAL):
    rows = paired_rows(mats, list(pvrs), list(pvrs), {}, {}, "ood", reps=400, seed=0)
    return {(r["pvr"], r["baseline"]): r for r in rows}


def test_shuffled_rows_and_columns_pair_the_same_runs():
    mats = _frames(np.random.default_rng(0))
    ref = _paired(mats)
    shuffled = {k: f.sample(frac=1.0, random_state=i).iloc[:, ::-1] for i, (k, f) in enumerate(mats.items())}
    got = _paired(shuffled)
    assert got.keys() == ref.keys() and (MEAN_PVRS, "global") in got
    for k, r in ref.items():
        for c in ("diff", "ci_low", "ci_high", "ratio", "ratio_low", "ratio_high"):
            assert got[k][c] == pytest.approx(r[c]), (k, c)
    # by label: the difference is the mean of the per-(task, seed) differences, whatever the row order
    d = (mats[("efficientnet_lite0", "afa")] - mats[("efficientnet_lite0", "global")]).to_numpy().mean()
    assert got[("efficientnet_lite0", "global")]["diff"] == pytest.approx(d)
    assert got[(MEAN_PVRS, "global")]["pvrs"] == "efficientnet_lite0 efficientnet_lite1"


def test_the_same_number_of_other_seeds_is_refused_naming_them():
    """Seeds {0, 1, 2, 3} against {0, 1, 2, 5}: same shape, so a pairing by position would have paired seed 3
    with seed 5 without a word."""
    mats = _frames(np.random.default_rng(1))
    f = mats[("efficientnet_lite1", "global")]
    mats[("efficientnet_lite1", "global")] = f.rename(index={3: 5})
    with pytest.raises(ValueError) as e:
        _paired(mats)
    msg = str(e.value)
    assert "efficientnet_lite1" in msg and "do not hold the same runs" in msg
    assert "(efficientnet_lite1/global, button-press-wall-v3, seed 3)" in msg
    assert "(efficientnet_lite1/afa, drawer-open-v3, seed 5)" in msg


def test_a_missing_task_is_refused_not_dropped():
    mats = _frames(np.random.default_rng(2))
    mats[("efficientnet_lite0", "afa")] = mats[("efficientnet_lite0", "afa")].drop(columns="drawer-open-v3")
    with pytest.raises(ValueError, match=r"\(efficientnet_lite0/afa, drawer-open-v3, seed 0\)"):
        _paired(mats)


def test_the_mean_over_pvrs_refuses_pvrs_of_other_runs():
    """Each PVR's two poolings agree, but lite1 lacks seed 3: its own row is fine, the mean over PVRs is not."""
    mats = _frames(np.random.default_rng(3))
    for q in ("global", "afa"):
        mats[("efficientnet_lite1", q)] = mats[("efficientnet_lite1", q)].drop(index=3)
    rows = paired_rows(mats, ["efficientnet_lite1"], ["efficientnet_lite1"], {}, {}, "id", reps=50, seed=0)
    assert rows and rows[0]["n_runs"] == 3
    with pytest.raises(ValueError, match=r"efficientnet_lite0, efficientnet_lite1.*\(efficientnet_lite1/afa, "
                                         r"button-press-wall-v3, seed 3\)"):  # fmt: skip
        _paired(mats)
    with pytest.raises(ValueError, match=r"mean over PVRs of PVR \(ood\).*\(efficientnet_lite1/global, "
                                         r"button-press-wall-v3, seed 3\)"):  # fmt: skip
        average_rows(mats, ["global"], REAL, "ood", reps=50, seed=0)


def test_averages_share_the_seed_draw_across_pvrs():
    """The average's interval is the one of stats.paired_bootstrap on the label-aligned blocks (one draw)."""
    mats = _frames(np.random.default_rng(4))
    row = average_rows(mats, ["afa"], REAL, "id", reps=500, seed=7)[0]
    blocks, tasks, seeds = aligned_blocks({(p, "afa"): mats[(p, "afa")] for p in REAL}, "test")
    assert tasks == sorted(TASKS) and seeds == SEEDS
    from afa.core.utils import stable_hash

    ref = stats.paired_bootstrap(blocks, blocks, reps=500, seed=stable_hash("average", 7, "afa", "id"),
                                 stat=stats.task_iqm)  # fmt: skip
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((ref["treated_low"], ref["treated_high"]))
    # 4 seeds: below MIN_SEEDS, so flagged (issue 42's one threshold)
    assert row["pvrs"] == " ".join(REAL) and row["n_runs"] == 4 and row["flag"] == stats.interval_flag(4, 0.0, 1.0)
