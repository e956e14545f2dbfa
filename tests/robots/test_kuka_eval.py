"""The pushing column of the Table II counterpart from hand-written episode rows."""

from __future__ import annotations

import csv

import pytest

from afa.robots.kuka_eval import COLUMNS, PAPER_TABLE_II_PUSH, kuka_table


def _write(path, pooling, domain, scores):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for seed, row in enumerate(scores):
            for e, s in enumerate(row):
                w.writerow({"pvr": "efficientnet_lite0", "pooling": pooling, "seed": seed, "domain": domain,
                            "episode": e, "score": s, "pos_error": 0.01 if s else 0.1, "yaw_error_deg": 1.0,
                            "steps": 70})


def test_kuka_table_means_intervals_and_the_papers_numbers(tmp_path):
    paths = [tmp_path / f"{p}_{d}.csv" for p in ("global", "afa") for d in ("id", "ood")]
    _write(paths[0], "global", "id", [[1, 1, 0, 0], [1, 0, 0, 0]])  # 3 of 8
    _write(paths[1], "global", "ood", [[0, 0, 0, 0], [0, 0, 0, 0]])
    _write(paths[2], "afa", "id", [[1, 1, 1, 1], [1, 1, 1, 1]])
    _write(paths[3], "afa", "ood", [[1, 0, 1, 0], [1, 1, 0, 0]])  # 4 of 8
    table = kuka_table(paths, tmp_path / "t.md", tmp_path / "t.csv", reps=200)
    cell = {(r.pooling, r.domain): r for r in table.itertuples()}
    assert cell["global", "id"].score == pytest.approx(37.5) and cell["afa", "ood"].score == pytest.approx(50.0)
    assert (cell["afa", "id"].ci_low, cell["afa", "id"].ci_high) == (100.0, 100.0)
    assert (cell["global", "ood"].ci_low, cell["global", "ood"].ci_high) == (0.0, 0.0)
    assert cell["global", "id"].ci_low < 37.5 < cell["global", "id"].ci_high
    assert all(r.n_episodes == 8 and r.n_seeds == 2 for r in table.itertuples())
    md = (tmp_path / "t.md").read_text()
    assert "| efficientnet_lite0 | PVR+AFA | 100.0 [100.0, 100.0] (n=8) | 50.0 [" in md
    rows = {line.split(" | ")[1]: line for line in md.splitlines() if line.startswith("| efficientnet_lite0")}
    assert rows["PVR+AFA"].endswith("| 80.0 | 100.0 |") and rows["PVR"].endswith("| 80.0 | 0.0 |")
    assert rows["PVR"].startswith("| efficientnet_lite0 | PVR | 37.5 [") and PAPER_TABLE_II_PUSH["afa", "id"] == 80.0
