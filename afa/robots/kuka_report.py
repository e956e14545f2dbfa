"""Table II with both columns, and the counterpart of the paper's Fig. 7 (pushing rollouts under changed light).

``table_real_world_both`` joins the SO-101 twin's table (``reports/table_real_world.csv``, pick and place,
``afa.robots.twin_table``) and the pushing twin's (``reports/table_real_world_push.csv``, the same
writer) into Table II's layout: one row per (PVR, method), the two tasks' ID and
OOD columns, each with its interval (flagged as the twins' tables flag it) and n, the paper's numbers beside. ``fig_push_rollouts`` stacks the frame
strips of a PVR and a PVR+AFA episode in one domain (by default ``ood``, whose light is changed) into one
figure: the paper's Fig. 7 shows the raw PVR's "miss-oriented" push under changed light.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from afa.io import atomic_path, require_file
from afa.robots.twin_table import METHOD_LABEL, flag

__all__ = ["table_real_world_both", "fig_push_rollouts"]

_TASKS = (("pick", "SO-101 pick and place", "the `twin_table` rule (world twin)"),
          ("push", "KUKA iiwa 14 planar pushing", "the `twin_table` rule (world kuka)"))


def _cell(row: Any) -> str:
    lo, hi = row["ci_low"], row["ci_high"]
    return f"{row['score']:.1f} [{lo:.1f}, {hi:.1f}]{flag(int(row['n_seeds']), lo, hi)} (n={int(row['n_rollouts'])})"


def table_real_world_both(pick_csv: str | os.PathLike, push_csv: str | os.PathLike, out_md: str | os.PathLike) -> Any:
    """Table II's two columns from the two twins' table CSVs (written atomically); returns the joined frame."""
    import pandas as pd

    frames = {k: pd.read_csv(require_file(p, rule)) for (k, _, rule), p in zip(_TASKS, (pick_csv, push_csv))}
    keys = sorted({(r.pvr, r.pooling) for df in frames.values() for r in df.itertuples()})
    head = "| PVR | method | " + " | ".join(
        f"{name} {d} | paper {d}" for _, name, _ in _TASKS for d in ("ID", "OOD")) + " |"
    lines = ["Table II counterpart, both columns: closed-loop success on the simulated SO-101 (pick and place: "
             "0.5 lifted + 0.5 placed) and KUKA LBR iiwa 14 (planar pushing: 1 on target within 2 cm and 10 "
             "degrees) twins; mean in %, 95% stratified-bootstrap interval over rollouts within seeds, n = seeds x "
             "rollouts; \u2020: the interval is flagged by afa.core.stats.interval_flag (degenerate, or too few seeds; the "
             "tables of each twin say which). Paper: DINOv3 on the real robots.", "", head, "|---|---|" + "---|" * 8]
    joined = []
    for pvr, pooling in keys:
        cells = []
        for k, _, _ in _TASKS:
            df = frames[k]
            for d in ("id", "ood"):
                hit = df[(df.pvr == pvr) & (df.pooling == pooling) & (df.domain == d)]
                row = hit.iloc[0] if len(hit) else None
                cells += ["" if row is None else _cell(row),
                          "" if row is None or pd.isna(row["paper"]) else f"{row['paper']:.1f}"]
                joined.append({"task": k, "pvr": pvr, "pooling": pooling, "domain": d,
                               "score": None if row is None else float(row["score"])})
        lines.append(f"| {pvr} | {METHOD_LABEL.get(pooling, pooling)} | " + " | ".join(cells) + " |")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return pd.DataFrame(joined)


def fig_push_rollouts(strips: Sequence[tuple[str, str | os.PathLike]], out_pdf: str | os.PathLike,
                      title: str = "") -> None:
    """One row per (label, frame-strip PNG), top camera frames left to right in time (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image

    if not strips:
        raise ValueError("fig_push_rollouts: no strips")
    images = [np.asarray(Image.open(require_file(p, "the `twin_eval` rule (world kuka)")).convert("RGB")) for _, p in strips]
    width = max(im.shape[1] for im in images)
    fig, axes = plt.subplots(len(images), 1, figsize=(12, 12 * sum(im.shape[0] for im in images) / width + 0.6),
                             squeeze=False)
    for ax, (label, _), im in zip(axes[:, 0], strips, images):
        ax.imshow(im)
        ax.set_axis_off()
        ax.set_title(label, loc="left", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp, format="pdf")
    plt.close(fig)
