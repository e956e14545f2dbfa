"""Masks of the analysis frames ``results/analysis/masks/{source}/{task}.h5`` (rule ``masks``).

One mask per frame of ``results/analysis/frames/{task}.h5``, same order: ``masks`` uint8 (N, H, W) with the
labels of :data:`afa.io.demos.MASK_LABELS` (0 scene, 1 robot, 2 object); ``distractors`` bool (N, H, W), the
simulator's distractor pixels of each frame (copied from the frames file whatever the source: distractors are
scene, so SAM2 is not prompted for them). Attributes: ``source``
(``simulator`` or ``sam2``), ``sam2`` (a short description of the SAM2 model and weights, "" for the
simulator), ``random_init`` (SAM2 with random weights: plumbing only, not a measurement), ``task``,
``frames_sha`` (sha256 of the frames file's attributes).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from afa.io.common import ArtifactError, atomic_path, open_h5, plain_attrs, rebuild_hint
from afa.io.demos import demos_sha

__all__ = ["RULE", "SOURCES", "MaskSet", "write_masks", "load_masks"]

RULE = "masks"
WHAT = "analysis masks"
SOURCES = ("simulator", "sam2")


@dataclass
class MaskSet:
    masks: np.ndarray  # (N, H, W) uint8
    source: str
    sam2: str
    random_init: bool
    attrs: dict[str, Any]
    distractors: np.ndarray  # (N, H, W) bool

    @property
    def note(self) -> str:
        return "SAM2 with random weights: masks are not meaningful" if self.random_init else ""


def write_masks(path: str | os.PathLike, masks: np.ndarray, source: str, frames_attrs: Any,
                distractors: np.ndarray, sam2: str = "", random_init: bool = False) -> None:
    """Write the (N, H, W) label masks and the (N, H, W) bool distractor masks of a frames file atomically."""
    import h5py

    if source not in SOURCES:
        raise ValueError(f"mask source must be one of {SOURCES}, got {source!r}")
    masks = np.asarray(masks, np.uint8)
    distractors = np.asarray(distractors, bool)
    if distractors.shape != masks.shape:
        raise ValueError(f"distractor masks {distractors.shape} and label masks {masks.shape} differ in shape")
    fa = plain_attrs(frames_attrs)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.create_dataset("masks", data=masks, chunks=(1, *masks.shape[1:]), compression="gzip")
        f.create_dataset("distractors", data=distractors, chunks=(1, *masks.shape[1:]), compression="gzip")
        f.attrs.update(source=source, sam2=sam2, random_init=bool(random_init), task=str(fa.get("task", "")),
                       frames_sha=demos_sha(fa))  # fmt: skip


def load_masks(path: str | os.PathLike) -> MaskSet:
    with open_h5(path, WHAT, RULE) as f:
        if "distractors" not in f:
            raise ArtifactError(f"{path} has no distractor masks (written by an older version); "
                                f"{rebuild_hint(path, RULE)}")  # fmt: skip
        a = plain_attrs(f.attrs)
        return MaskSet(masks=f["masks"][...], source=str(a["source"]), sam2=str(a.get("sam2", "")),
                       random_init=bool(a.get("random_init", False)), attrs=a,
                       distractors=f["distractors"][...].astype(bool))  # fmt: skip
