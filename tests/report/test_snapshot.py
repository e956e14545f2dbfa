"""A snapshot's raw per-run results re-render its success tables and Fig. 4 byte for byte (issue 32)."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pandas as pd
import pytest

from afa.io.rollouts import COLUMNS as ROLLOUT_COLUMNS
from afa.io.rollouts import write_rollouts
from afa.report.__main__ import main as report_main
from afa.report.common import FLAG_MARK, NO_CI
from afa.report.legacy import WITHDRAWN
from afa.report.snapshot import RUN_COLUMNS, RUNS_NAME, SUCCESS_FILES, render_success, rerender, write_runs

PVRS = (("efficientnet_lite0", 0), ("efficientnet_lite1", 0), ("random_vit_t16", 1))
TASKS = ("button-press-wall-v3", "drawer-open-v3")
SEEDS = (0, 1, 2)
#: an interval cell of a Markdown table: "12.3 [4.5, 67.8]" or "1.05 [0.98, 1.22]", and what follows it
INTERVAL = re.compile(r"(-?\d+(?:\.\d+)?) \[(-?\d+(?:\.\d+)?|-), (-?\d+(?:\.\d+)?|-)\](\S*)")


def unflagged_intervals(text: str) -> list[str]:
    """Every interval of ``text`` not followed by the flag mark."""
    return [m[0] for m in INTERVAL.finditer(text) if not m[4].startswith(FLAG_MARK)]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """What rule report does with a tiny study's rollout tables: the success tables, Fig. 4 and runs.csv."""
    root = tmp_path_factory.mktemp("study")
    rng = np.random.default_rng(0)
    paths = []
    for pvr, rand in PVRS:
        for pooling in ("global", "afa"):
            for task in TASKS:
                for seed in SEEDS:
                    rows = [dict(pvr=pvr, pooling=pooling, task=task, seed=seed, domain=d, rollout=i,
                                 success=int(rng.random() < 0.6), steps=40, error="",
                                 scene=json.dumps({"domain": d, "rollout": i}), random_init=rand)
                            for d in ("id", "lighting", "texture") for i in range(3)]  # fmt: skip
                    path = root / "results" / pvr / pooling / task / f"seed{seed}" / "rollouts.csv"
                    path.parent.mkdir(parents=True)
                    write_rollouts(path, rows)
                    paths.append(path)
    reports = root / "reports"
    reports.mkdir()
    render_success(paths, reports, reps=300)
    write_runs(paths, reports / RUNS_NAME, "0123abc")
    return reports, paths


def test_runs_hold_every_rollout_with_its_commit(run):
    reports, paths = run
    runs = pd.read_csv(reports / RUNS_NAME, keep_default_na=False)
    assert list(runs.columns) == list(RUN_COLUMNS) and (runs["commit"] == "0123abc").all()
    assert len(runs) == len(PVRS) * 2 * len(TASKS) * len(SEEDS) * 3 * 3
    assert not runs.duplicated(["pvr", "pooling", "task", "seed", "domain", "rollout"]).any()
    first = pd.read_csv(paths[0], keep_default_na=False)
    assert runs.iloc[: len(first)][list(ROLLOUT_COLUMNS)].astype(str).equals(first.astype(str))


def test_rerender_is_byte_identical_to_the_run(run, tmp_path):
    reports, _ = run
    snapshot = tmp_path / "snapshot"
    snapshot.mkdir()
    shutil.copy(reports / RUNS_NAME, snapshot / RUNS_NAME)
    shutil.copy(reports / SUCCESS_FILES["out_md"], snapshot / SUCCESS_FILES["out_md"])  # states its replicates
    files = rerender(snapshot, tmp_path / "again")
    assert sorted(f.name for f in files) == sorted(SUCCESS_FILES.values())
    for name in SUCCESS_FILES.values():
        assert (tmp_path / "again" / name).read_bytes() == (reports / name).read_bytes(), name
    # the command does the same, into the snapshot itself
    assert report_main(["rerender", str(snapshot)]) == 0
    for name in SUCCESS_FILES.values():
        assert (snapshot / name).read_bytes() == (reports / name).read_bytes(), name


def test_every_interval_of_the_tables_is_flagged_at_three_seeds(run):
    reports, _ = run
    md = (reports / SUCCESS_FILES["out_md"]).read_text()
    assert INTERVAL.search(md) and unflagged_intervals(md) == []
    for key in ("out_csv", "out_paired_csv", "out_averages_csv"):
        df = pd.read_csv(reports / SUCCESS_FILES[key], keep_default_na=False)
        assert (df["n_runs"] == 3).all() and (df["flag"] != "").all(), key


def test_a_snapshot_without_runs_says_what_it_can_do(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="runs.csv is missing.*--from-tables"):
        rerender(tmp_path)
    assert report_main(["rerender", str(tmp_path)]) == 2
    assert "--from-tables" in capsys.readouterr().err


def test_from_tables_reflags_and_withdraws_the_averages_over_pvrs(run, tmp_path):
    reports, _ = run
    old = tmp_path / "old"
    shutil.copytree(reports, old)
    (old / RUNS_NAME).unlink()
    paired = pd.read_csv(old / SUCCESS_FILES["out_paired_csv"], keep_default_na=False)
    paired.drop(columns="pvrs").to_csv(old / SUCCESS_FILES["out_paired_csv"], index=False, float_format="%.6g")
    assert report_main(["rerender", str(old), "--from-tables"]) == 0
    new = pd.read_csv(old / SUCCESS_FILES["out_paired_csv"], keep_default_na=False, na_values=[""])
    mean = new[new["n_pvrs"] > 1]
    assert len(mean) and mean["ci_low"].isna().all() and (mean["flag"] == WITHDRAWN).all()
    assert (mean["pvrs"] == "efficientnet_lite0 efficientnet_lite1").all()
    single = new[new["n_pvrs"] == 1].reset_index(drop=True)
    ref = paired[paired["n_pvrs"] == 1].reset_index(drop=True)
    np.testing.assert_allclose(single["ci_low"].astype(float), ref["ci_low"].astype(float))  # kept
    np.testing.assert_allclose(mean["diff"].astype(float), paired.loc[paired["n_pvrs"] > 1, "diff"].astype(float))
    md = (old / SUCCESS_FILES["out_md"]).read_text()
    assert NO_CI in md and unflagged_intervals(md) == []
    assert (old / SUCCESS_FILES["out_csv"]).read_bytes() == (reports / SUCCESS_FILES["out_csv"]).read_bytes()
