"""The policies' capacity per (PVR, pooling): the width of the pooled vector and the trainable parameters.

The poolings give the policy inputs of very different widths (Spatial Softmax 2 x keypoints, TokenLearner
tokens x C, AFA and the global feature C), so a success difference between poolings is also one of capacity;
this table says how large each is. Read from the trained checkpoints (``afa.policy.load_policy``): the PVR is
frozen and not part of them, so every parameter counted is trained.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from afa.io import atomic_path, display_label
from afa.report.common import md_table, pooling_label, pooling_order, pvr_label

__all__ = ["CAPACITY_COLUMNS", "capacity_rows", "write_capacity_table"]

CAPACITY_COLUMNS = ("pvr", "label", "random_init", "pooling", "in_features", "grid", "out_features",
                    "pooling_params", "policy_params")  # fmt: skip


def capacity_rows(policy_paths: Sequence[str | os.PathLike]) -> list[dict[str, Any]]:
    """One row per (PVR, pooling) of the checkpoints (the first of each; all of a pair have one architecture).

    Raises ValueError when two checkpoints of one (PVR, pooling) differ in width or parameter count.
    """
    from afa.policy import load_policy

    rows: dict[tuple[str, str], dict[str, Any]] = {}
    for path in policy_paths:
        policy, cfg = load_policy(path)
        pvr = str(cfg.get("pvr") or Path(path).parents[3].name)
        pooling = str(cfg["pooling"])
        row = {"pvr": pvr, "label": pvr_label(pvr), "random_init": bool(cfg.get("random_init", False)),
               "pooling": pooling, "in_features": int(policy.pooling.in_features),
               "grid": "x".join(map(str, cfg["grid"])) if cfg.get("grid") else "-",
               "out_features": int(policy.pooling.out_features),
               "pooling_params": sum(p.numel() for p in policy.pooling.parameters() if p.requires_grad),
               "policy_params": sum(p.numel() for p in policy.parameters() if p.requires_grad)}  # fmt: skip
        seen = rows.setdefault((pvr, pooling), row)
        if (seen["out_features"], seen["policy_params"]) != (row["out_features"], row["policy_params"]):
            raise ValueError(f"checkpoints of {pvr}/{pooling} differ in architecture ({path}); retrain them with one config")
    pvrs = list(dict.fromkeys(k[0] for k in rows))
    order = pooling_order([k[1] for k in rows])
    return [rows[(p, q)] for p in pvrs for q in order if (p, q) in rows]


def write_capacity_table(policy_paths: Sequence[str | os.PathLike], out_md: str | os.PathLike,
                         out_csv: str | os.PathLike | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """``reports/table_capacity.md`` (and CSV, columns :data:`CAPACITY_COLUMNS`) from policy checkpoints."""
    rows = capacity_rows(policy_paths)
    if not rows:
        raise ValueError("no policy checkpoint given: the capacity table needs one per (PVR, pooling)")
    body = [[display_label(r["label"], r["random_init"]), pooling_label(r["pooling"]), str(r["in_features"]), r["grid"],
             f"{r['out_features']:,}", f"{r['pooling_params']:,}", f"{r['policy_params']:,}"] for r in rows]  # fmt: skip
    text = (
        "# Policy capacity per PVR and pooling (from the trained checkpoints)\n\n"
        "C: the PVR's token width; grid: its token grid; output width: the pooled vector the MLP reads (plus 4 "
        "proprioceptive inputs); parameters: trainable, pooling alone and whole policy (pooling + MLP; the PVR "
        "is frozen). Differences in success between poolings are also differences in these.\n\n"
        + md_table(["PVR", "Policy", "C", "grid", "output width", "pooling params", "policy params"], body)
    )
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text(text)
    if out_csv is not None:
        import pandas as pd

        with atomic_path(out_csv) as tmp:
            pd.DataFrame(rows, columns=list(CAPACITY_COLUMNS)).to_csv(tmp, index=False)
    return rows
