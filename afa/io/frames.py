"""The analysis frames ``results/analysis/frames/{task}.h5`` (rule ``analysis_frames``).

``N`` frames, images ``H x W``: ``images`` uint8 (N, H, W, 3) gzip; ``masks`` uint8 (N, H, W) gzip (the
simulator's labels, :data:`afa.io.demos.MASK_LABELS`); ``distractors`` bool (N, H, W) gzip (pixels showing a
distractor of the ``distractors`` or ``combined`` scenes; labelled 0 scene in ``masks``); ``proprio`` float32 (N, 4); ``domain`` str (N,)
(``demo``, ``id``, ``lighting``, ...); ``split`` str (N,) (``train`` for demo frames, else ``eval``);
``rollout`` int32 (N,) (layout and scene index); ``step`` int32 (N,); ``solved`` bool (N,) (solved at or
before this step); ``object_px`` float32 (N, 2) (``(x, y)`` pixel of the object of interest, NaN if unknown);
``scene`` str (N,) (JSON of the scene applied, ``{}`` in ``demo`` and ``id``). Attributes: ``task``,
``camera``, ``image_size``, ``domains`` (JSON), ``frames_per_domain``, ``n_rollouts``, ``max_steps``,
``env_config`` (JSON), ``afa_version``.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from afa.io.common import ArtifactError, atomic_path, open_h5, plain_attrs, rebuild_hint

__all__ = ["RULE", "STRING_FIELDS", "write_frames", "load_frames"]

RULE = "analysis_frames"
WHAT = "analysis frames"
STRING_FIELDS = ("domain", "split", "scene")


def write_frames(path: str | os.PathLike, rec: dict[str, list[Any]], attrs: dict[str, Any]) -> None:
    """Write recorded frames (lists per field, one entry per frame) atomically."""
    import h5py

    n = len(rec["images"])
    H, W = np.asarray(rec["images"][0]).shape[:2]
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.create_dataset("images", data=np.stack(rec["images"]).astype(np.uint8), chunks=(1, H, W, 3), compression="gzip")
        f.create_dataset("masks", data=np.stack(rec["masks"]).astype(np.uint8), chunks=(1, H, W), compression="gzip")
        f.create_dataset("distractors", data=np.stack(rec["distractors"]).astype(bool), chunks=(1, H, W),
                         compression="gzip")
        f["proprio"] = np.stack(rec["proprio"]).astype(np.float32)
        for key in STRING_FIELDS:
            f.create_dataset(key, data=rec[key], dtype=h5py.string_dtype())
        f["rollout"] = np.asarray(rec["rollout"], np.int32)
        f["step"] = np.asarray(rec["step"], np.int32)
        f["solved"] = np.asarray(rec["solved"], bool)
        f["object_px"] = np.asarray(rec["object_px"], np.float32).reshape(n, 2)
        f.attrs.update(attrs)


def load_frames(path: str | os.PathLike, fields: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Read a frames file (all fields, or ``fields``) into numpy arrays (strings decoded) plus ``attrs``."""
    out: dict[str, Any] = {}
    with open_h5(path, WHAT, RULE) as f:
        for key in fields or tuple(f):
            if key not in f:
                raise ArtifactError(f"{path} has no dataset '{key}' (written by an older version?); "
                                    f"{rebuild_hint(path, RULE)}")  # fmt: skip
            a = f[key][()]
            if a.dtype.kind in "SO":
                a = np.array([x.decode() if isinstance(x, bytes) else str(x) for x in a])
            out[key] = a
        out["attrs"] = plain_attrs(f.attrs)
    return out
