"""Table II's counterpart from hand-written rollout rows, one writer for both twins (afa.robots.twin_table):
means, intervals, the world's own columns, per-seed rows, the paired difference, the paper's numbers, and the
one flag rule (afa.core.stats.interval_flag) on every interval, said in the caption only where it applies."""

from __future__ import annotations

import csv

import pytest

from afa.robots.twin_table import twin_table
from afa.sim.tabletop import get_world

SCORES = {("global", "id"): [[1, 1, 0, 0], [1, 0, 0, 0]], ("global", "ood"): [[0, 0, 0, 0], [0, 0, 0, 0]],
          ("afa", "id"): [[1, 1, 1, 1], [1, 1, 1, 1]], ("afa", "ood"): [[1, 0, 1, 0], [1, 1, 0, 0]]}
OWN = {"twin": lambda s: {"lifted": int(s > 0), "placed": int(s == 1)},
       "kuka": lambda s: {"pos_error": 0.01 if s else 0.1, "yaw_error_deg": 1.0}}


def _write(world, path, pooling, domain, scores, seeds):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=world.columns)
        w.writeheader()
        for seed, row in zip(seeds, scores):
            for r, s in enumerate(row):
                w.writerow({"pvr": "e", "pooling": pooling, "seed": seed, "domain": domain, "rollout": r,
                            "score": s, **OWN[world.name](s), "steps": 70})


@pytest.mark.parametrize("name", ["twin", "kuka"])
def test_table_cells_per_seed_rows_paired_difference_and_the_papers_numbers(tmp_path, name):
    world = get_world(name)
    paths = []
    for (pooling, domain), scores in SCORES.items():
        paths.append(tmp_path / f"{pooling}_{domain}.csv")
        _write(world, paths[-1], pooling, domain, scores, seeds=(0, 1))
    table = twin_table(name, paths, tmp_path / "t.md", tmp_path / "t.csv", reps=200)
    cell = {(r.pooling, r.domain): r for r in table.itertuples()}
    assert cell["global", "id"].score == pytest.approx(37.5) and cell["afa", "ood"].score == pytest.approx(50.0)
    assert (cell["afa", "id"].ci_low, cell["afa", "id"].ci_high) == (100.0, 100.0)
    assert cell["global", "id"].ci_low < 37.5 < cell["global", "id"].ci_high
    assert all(r.n_rollouts == 8 and r.n_seeds == 2 for r in table.itertuples())
    assert cell["global", "id"].per_seed == "50.0 / 25.0"
    md = (tmp_path / "t.md").read_text()
    rows: dict[str, str] = {}
    for line in md.splitlines():  # the first table's rows (the per-seed table repeats the methods)
        if line.startswith("| e | PVR"):
            rows.setdefault(line.split(" | ")[1], line)
    paper = [world.paper[(p, d)] for p in ("afa", "global") for d in ("id", "ood")]
    assert rows["PVR+AFA"].startswith("| e | PVR+AFA | 100.0 [100.0, 100.0]\u2020 (n=8) | 50.0 [")
    assert rows["PVR+AFA"].endswith(f"| {paper[0]:.1f} | {paper[1]:.1f} |")
    assert rows["PVR"].endswith(f"| {paper[2]:.1f} | {paper[3]:.1f} |")
    assert "\u2020: 2 seeds: too few for a bootstrap interval; degenerate: all resamples equal" in md
    assert "| e | id | +62.5 [" in md and "| e | ood | +50.0 [" in md  # paired: afa - global per scene
    assert "| e | PVR | 50.0 / 25.0 | 0.0 / 0.0 |" in md
    extra = {"twin": "success", "kuka": "median_pos_error_mm"}[name]
    assert extra in table.columns


def test_a_table_of_many_seeds_flags_only_its_degenerate_intervals(tmp_path):
    world = get_world("twin")
    seeds = range(6)
    for (pooling, domain), scores in SCORES.items():
        _write(world, tmp_path / f"{pooling}_{domain}.csv", pooling, domain, [scores[s % 2] for s in seeds], seeds)
    twin_table("twin", sorted(tmp_path.glob("*.csv")), tmp_path / "t.md", tmp_path / "t.csv", reps=200)
    md = (tmp_path / "t.md").read_text()
    assert "too few" not in md and "\u2020: degenerate: all resamples equal" in md
    first = md.split("| e | PVR | ")[1].split("\n")[0]
    assert first.startswith("37.5 [") and first.split(" | ")[0].endswith("] (n=24)")  # id: an interval, unflagged
    assert first.split(" | ")[1] == "0.0 [0.0, 0.0]\u2020 (n=24)"  # ood: all 0, degenerate
