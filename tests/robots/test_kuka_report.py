"""Table II with both columns from the two twins' table CSVs, and the Fig. 7 counterpart's layout."""

from __future__ import annotations

import numpy as np
import pandas as pd

from afa.robots.kuka_report import fig_push_rollouts, table_real_world_both


def test_both_columns_side_by_side_with_the_papers_numbers(tmp_path):
    pick = pd.DataFrame([
        {"pvr": "e", "pooling": "afa", "domain": "id", "score": 7.5, "ci_low": 0.0, "ci_high": 20.0, "n_rollouts": 20,
         "n_seeds": 1, "lifted": 0.1, "paper": 85.0},
        {"pvr": "e", "pooling": "global", "domain": "ood", "score": 0.0, "ci_low": 0.0, "ci_high": 0.0,
         "n_rollouts": 20, "n_seeds": 1, "lifted": 0.0, "paper": 17.5},
    ])
    push = pd.DataFrame([
        {"pvr": "e", "pooling": "afa", "domain": "ood", "score": 65.0, "ci_low": 45.0, "ci_high": 85.0,
         "n_rollouts": 60, "n_seeds": 3, "median_pos_error_mm": 12.0, "paper": 100.0},
    ])
    pick.to_csv(tmp_path / "pick.csv", index=False)
    push.to_csv(tmp_path / "push.csv", index=False)
    out = table_real_world_both(tmp_path / "pick.csv", tmp_path / "push.csv", tmp_path / "t.md")
    rows = [line for line in (tmp_path / "t.md").read_text().splitlines() if line.startswith("| e |")]
    assert rows == [
        "| e | PVR+AFA | 7.5 [0.0, 20.0]\u2020 (n=20) | 85.0 |  |  |  |  | 65.0 [45.0, 85.0]\u2020 (n=60) | 100.0 |",
        "| e | PVR |  |  | 0.0 [0.0, 0.0]\u2020 (n=20) | 17.5 |  |  |  |  |",
    ]
    assert len(out) == 8 and out["score"].notna().sum() == 3


def test_fig_push_rollouts_writes_one_row_per_strip(tmp_path):
    from PIL import Image

    paths = []
    for k in range(2):
        p = tmp_path / f"s{k}.png"
        Image.fromarray(np.full((16, 64, 3), 40 * k, np.uint8)).save(p)
        paths.append((f"row {k}", p))
    fig_push_rollouts(paths, tmp_path / "fig.pdf", "ood")
    assert (tmp_path / "fig.pdf").read_bytes()[:4] == b"%PDF"
