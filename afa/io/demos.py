"""The demonstrations file ``results/demos/{task}.h5`` (rule ``demos``): names, writer and reader.

Flat per-frame arrays, the frames of all kept episodes concatenated (``N`` frames, images ``H x W``):
``images`` uint8 (N, H, W, 3) and ``masks`` uint8 (N, H, W) (:data:`MASK_LABELS`), both gzip, one frame a
chunk; ``proprio`` float32 (N, 4); ``actions`` float32 (N, 4); ``success`` bool (N,); ``episode`` int32 (N,)
(index among the kept demos); ``step`` int32 (N,); group ``episodes``: ``offsets`` int64 (E + 1,),
``layout_index`` int32 (E,) (the try that made it), ``layout_seed`` int64 (E,). Attributes: ``task``,
``camera``, ``image_size``, ``shadows``, ``multisample``, ``n_episodes``, ``n_episodes_requested``,
``n_tries``, ``max_steps``, ``split`` (``train``, or ``val`` for ``{task}-val.h5``), versions, ``config``
(JSON) and ``mask_labels`` (JSON).
Frame ``t`` of an episode holds the observation before action ``t``; ``success[t]`` is the flag after it.
Demos imported from a LeRobot dataset (:mod:`afa.robots.importer`) use the same layout with images of the
camera's own (H, W), state/action widths of the arm, no ``success`` and masks only when the dataset has them;
their attributes add ``source: lerobot``, ``split``, ``fps`` and ``lerobot`` (JSON: keys, fps, camera, episodes).
"""

from __future__ import annotations

import hashlib
import json
import os
from typing import Any

import numpy as np

from afa.io.common import ArtifactError, open_h5, plain_attrs, rebuild_hint

__all__ = ["RULE", "MASK_LABELS", "FRAME_DATASETS", "create_datasets", "append_episode", "write_index",
           "create_image_datasets", "write_frame_arrays", "mask_labels_json", "read_demos", "read_attrs",
           "demos_sha", "open_demos"]

RULE = "demos"
WHAT = "demonstrations"
#: Pixel labels of the simulator masks.
MASK_LABELS: dict[int, str] = {0: "scene", 1: "robot", 2: "object"}
#: Per-frame datasets besides the images and masks: (name, dtype, shape of one frame).
FRAME_DATASETS: tuple[tuple[str, Any, tuple[int, ...]], ...] = (
    ("proprio", np.float32, (4,)),
    ("actions", np.float32, (4,)),
    ("success", bool, ()),
    ("episode", np.int32, ()),
    ("step", np.int32, ()),
)


def create_datasets(f: Any, size: int, max_steps: int) -> None:
    """Empty, resizable datasets of a demos file open for writing."""
    for key, tail in (("images", (size, size, 3)), ("masks", (size, size))):
        f.create_dataset(key, (0, *tail), np.uint8, maxshape=(None, *tail), chunks=(1, *tail),
                         compression="gzip", compression_opts=4)  # fmt: skip
    for key, dtype, tail in FRAME_DATASETS:
        f.create_dataset(key, (0, *tail), dtype, maxshape=(None, *tail), chunks=(max_steps, *tail), compression="gzip")


def append_episode(f: Any, ep: dict[str, np.ndarray], episode: int) -> None:
    """Append one episode (``images``, ``masks``, ``proprio``, ``actions``, ``success`` arrays)."""
    n = len(ep["actions"])
    ep = dict(ep, episode=np.full(n, episode, np.int32), step=np.arange(n, dtype=np.int32))
    for key, arr in ep.items():
        d = f[key]
        start = d.shape[0]
        d.resize(start + n, axis=0)
        d[start:] = arr


def create_image_datasets(f: Any, n: int, hw: tuple[int, int], masks: bool) -> tuple[Any, Any]:
    """Fixed-size ``images`` (and ``masks`` if asked) datasets for ``n`` frames of ``hw`` = (H, W) pixels
    (real cameras need not be square); returns (images, masks or None)."""
    H, W = int(hw[0]), int(hw[1])
    img = f.create_dataset("images", (n, H, W, 3), np.uint8, chunks=(1, H, W, 3), compression="gzip", compression_opts=4)
    msk = f.create_dataset("masks", (n, H, W), np.uint8, chunks=(1, H, W), compression="gzip", compression_opts=4) if masks else None
    return img, msk


def write_frame_arrays(f: Any, proprio: np.ndarray, actions: np.ndarray, episode: np.ndarray, step: np.ndarray,
                       episode_groups: dict[str, np.ndarray] | None = None) -> None:
    """The per-frame arrays of a demos file written at once, and the ``episodes`` group (``offsets`` from
    ``episode``, plus ``episode_groups``)."""
    f.create_dataset("proprio", data=np.asarray(proprio, np.float32))
    f.create_dataset("actions", data=np.asarray(actions, np.float32))
    f.create_dataset("episode", data=np.asarray(episode, np.int32))
    f.create_dataset("step", data=np.asarray(step, np.int32))
    counts = np.bincount(episode)
    eps = f.create_group("episodes")
    eps.create_dataset("offsets", data=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64))
    for k, v in (episode_groups or {}).items():
        eps.create_dataset(k, data=v)


def mask_labels_json() -> str:
    return json.dumps({str(k): v for k, v in MASK_LABELS.items()})


def write_index(f: Any, offsets: list[int], layout_index: list[int], layout_seeds: list[int], attrs: dict[str, Any]) -> None:
    """The ``episodes`` group and the file's attributes (``mask_labels`` added here)."""
    eps = f.create_group("episodes")
    eps.create_dataset("offsets", data=np.asarray(offsets, np.int64))
    eps.create_dataset("layout_index", data=np.asarray(layout_index, np.int32))
    eps.create_dataset("layout_seed", data=np.asarray(layout_seeds, np.int64))
    f.attrs.update({**attrs, "mask_labels": mask_labels_json()})


def open_demos(path: str | os.PathLike):
    """Open a demos file for reading (a context manager); a broken file raises naming it and its rule."""
    return open_h5(path, WHAT, RULE)


def _check(f: Any, path: Any, fields: tuple[str, ...]) -> None:
    missing = [k for k in fields if k not in f]
    if missing:
        raise ArtifactError(f"{path} has no dataset(s) {missing}; is it a demos file? {rebuild_hint(path, RULE)}")


def read_attrs(path: str | os.PathLike) -> dict[str, Any]:
    """The attributes of a demos file as plain values."""
    with open_demos(path) as f:
        return plain_attrs(f.attrs)


def read_demos(path: str | os.PathLike, fields: tuple[str, ...] = ("proprio", "actions", "episode")) -> dict[str, Any]:
    """Read ``fields`` of a demos file into numpy arrays, plus ``attrs`` (plain values)."""
    with open_demos(path) as f:
        _check(f, path, fields)
        out: dict[str, Any] = {k: f[k][...] for k in fields}
        out["attrs"] = plain_attrs(f.attrs)
    return out


def demos_sha(attrs: Any) -> str:
    """sha256 of a demos file's attributes (sorted JSON): ties a feature cache to the demos that made it."""
    return hashlib.sha256(json.dumps(plain_attrs(attrs), sort_keys=True, default=str).encode()).hexdigest()
