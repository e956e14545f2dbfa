"""Stage ``masks``: robot and task-object masks of the analysis frames, from the simulator or from SAM2.

``results/analysis/masks/{source}/{task}.h5`` (:mod:`afa.io.masks`), read by the attention metrics and by
the SAM2-vs-simulator IoU table, so SAM2 runs once per task on the frames, not once per policy.
``simulator`` copies the exact segmentation recorded with the frames; ``sam2`` runs SAM2.1 Hiera-T
prompted from it (:mod:`afa.analysis.sam2`). Either way the file carries the simulator's distractor pixels.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from afa.io import frames as frames_file
from afa.io import masks as masks_file
from afa.io.common import atomic_path

__all__ = ["make_masks", "sam2_iou"]

log = logging.getLogger(__name__)


def make_masks(frames_path: str | os.PathLike, out_path: str | os.PathLike, source: str = "simulator",
               sam2_checkpoint: str | os.PathLike | None = None, random_init: bool = False) -> None:
    """Write the masks of every frame of ``frames_path`` from ``source`` (``simulator`` or ``sam2``).

    ``random_init`` builds SAM2 with random weights (plumbing tests only; the file says so).
    """
    if source not in masks_file.SOURCES:
        raise ValueError(f"mask source must be one of {masks_file.SOURCES}, got {source!r}")
    fields = ("images", "masks", "distractors") if source == "sam2" else ("masks", "distractors")
    fr = frames_file.load_frames(frames_path, fields=fields)
    if source == "simulator":
        masks_file.write_masks(out_path, fr["masks"], "simulator", fr["attrs"], fr["distractors"])
        return
    from afa.analysis.sam2 import Sam2Segmenter, prompts_from_sim_mask

    seg = Sam2Segmenter(checkpoint=sam2_checkpoint, random_init=random_init)
    masks = seg.segment(fr["images"], [prompts_from_sim_mask(m) for m in fr["masks"]])
    masks_file.write_masks(out_path, masks, "sam2", fr["attrs"], fr["distractors"], sam2=seg.source,
                           random_init=seg.random_init)  # fmt: skip
    log.info("SAM2 masks of %d frames of %s -> %s", len(masks), frames_path, out_path)


def sam2_iou(frames_paths: Sequence[str | os.PathLike], masks_paths: Sequence[str | os.PathLike],
             out_csv: str | os.PathLike) -> Any:
    """IoU of SAM2 masks (the ``masks`` rule's ``sam2`` files) against the simulator's, per task and label.

    Columns: ``task, label, n_frames, iou, iou_sd, sam2, note``; ``label`` is ``robot``, ``object`` or
    ``foreground``.
    """
    import pandas as pd

    from afa.analysis.sam2 import mask_iou

    rows = []
    for fpath, mpath in zip(frames_paths, masks_paths, strict=True):
        fr = frames_file.load_frames(fpath, fields=("masks",))
        ms = masks_file.load_masks(mpath)
        if ms.source != "sam2" or ms.masks.shape != fr["masks"].shape:
            raise ValueError(f"{mpath} is not the SAM2 masks of {fpath} (source {ms.source}, shape {ms.masks.shape})")
        ious = [mask_iou(p, r) for p, r in zip(ms.masks, fr["masks"])]
        for lab in ("robot", "object", "foreground"):
            v = np.array([d[lab] for d in ious], float)
            ok = np.isfinite(v).any()
            rows.append({"task": fr["attrs"]["task"], "label": lab, "n_frames": int(np.isfinite(v).sum()),
                         "iou": float(np.nanmean(v)) if ok else math.nan, "iou_sd": float(np.nanstd(v)) if ok else math.nan,
                         "sam2": ms.sam2, "note": "random weights: not a measurement" if ms.random_init else ""})  # fmt: skip
    df = pd.DataFrame(rows)
    with atomic_path(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    return df
