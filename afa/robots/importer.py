"""Stage ``lerobot_import``: one split of a LeRobot dataset written in the pipeline's demos layout.

``results/demos/{name}.h5`` holds the training episodes, ``results/demos/{name}-test.h5`` the held-out
in-domain ones and ``results/demos/{name}-ood.h5`` the out-of-domain ones, so the ``features`` stage and
training read a real dataset exactly as they read simulated demos. The layout is that of ``afa.sim.demos``:
``images`` uint8 (N, H, W, 3) at the camera's own size (each PVR resizes to its input; an entry of k cameras
gives (N, H, k * W, 3), the views side by side in the entry's order, and the attribute ``views`` = k), ``proprio``
float32 (N, P) from the state key, ``actions`` float32 (N, A) from the action key, ``episode`` (0-based
within the file, in ascending LeRobot episode order) and ``step`` int32 (N,), ``episodes/offsets`` and
``episodes/source_index`` (the LeRobot episode indices), ``masks`` uint8 (N, H, W) only when the entry
says ``masks: true``. There is no ``success`` dataset: a recording has no success flag. The attribute
``lerobot`` (JSON) records the dataset, keys, names, fps and split, which the policy checkpoint keeps
for deployment (``afa.robots.deploy``).
"""

from __future__ import annotations

import json
import logging
import os
import time
from typing import Any

import numpy as np

import afa
from afa.io import atomic_path
from afa.io import demos as demos_file
from afa.robots.source import MASKS_FILE, RealDataset, check_source

__all__ = ["import_split", "open_lerobot"]

log = logging.getLogger("afa.robots")


def open_lerobot(ds: RealDataset, episodes: list[int] | None = None) -> Any:
    """The dataset through LeRobot's own reader (offline: from ``ds.path``), video frames as uint8."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(ds.repo, root=ds.path, episodes=episodes, return_uint8=True)


def _hwc_uint8(img: Any) -> np.ndarray:
    a = img.numpy() if hasattr(img, "numpy") else np.asarray(img)
    if a.ndim == 3 and a.shape[0] == 3 and a.shape[-1] != 3:
        a = a.transpose(1, 2, 0)  # LeRobot returns (C, H, W)
    if a.dtype != np.uint8:  # float frames in [0, 1] (image features without return_uint8)
        a = np.clip(np.rint(a.astype(np.float64) * 255.0), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(a)


def import_split(ds: RealDataset, split: str, out_path: str | os.PathLike, progress: bool = True) -> dict[str, Any]:
    """Write the episodes of ``split`` ("train", "test" or "ood") of ``ds`` as a demos file.

    Returns:
        Stats: name, split, n_episodes, n_frames, seconds.

    Raises:
        RealDatasetError: the entry does not match the dataset (checked before reading any frame).
        ValueError: the split has no episodes, or a frame's state/action is not finite.
    """
    import h5py

    facts = check_source(ds)
    episodes = sorted(ds.episodes(split))
    if not episodes:
        raise ValueError(f"real dataset {ds.name!r}: split {split!r} has no episodes")
    t0 = time.perf_counter()
    src = open_lerobot(ds, episodes)
    n = len(src)
    H, W, _ = facts["image_shape"]
    P, A = facts["state_dim"], facts["action_dim"]
    masks_src = None
    with atomic_path(out_path) as tmp, h5py.File(tmp, "w") as f:
        if ds.masks:
            masks_src = h5py.File(ds.path / MASKS_FILE, "r")
        img_ds, mask_ds = demos_file.create_image_datasets(f, n, (H, W), masks=masks_src is not None)
        proprio, actions, episode, step, source_index = _read_frames(src, ds, split, episodes, img_ds,
                                                                     (H, W, P, A), progress)  # fmt: skip
        _check_finite(ds, episodes, episode, proprio, actions)
        if mask_ds is not None:
            _copy_masks(masks_src, mask_ds, source_index, (H, W))
            masks_src.close()
        demos_file.write_frame_arrays(f, proprio, actions, episode, step,
                                      {"source_index": np.asarray(episodes, np.int64)})  # fmt: skip
        f.attrs.update(_split_attrs(ds, split, episodes, facts))
        if masks_src is not None:
            f.attrs["mask_labels"] = demos_file.mask_labels_json()
    stats = {"name": ds.name, "split": split, "n_episodes": len(episodes), "n_frames": n,
             "seconds": round(time.perf_counter() - t0, 2)}
    log.info("import %s", stats)
    return stats


def _read_frames(src: Any, ds: RealDataset, split: str, episodes: list[int], img_ds: Any,
                 dims: tuple[int, int, int, int], progress: bool) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Every frame of ``src``: its image into ``img_ds``; (proprio, actions, episode, step, source_index)."""
    from tqdm.auto import tqdm

    n = len(src)
    H, W, P, A = dims
    proprio = np.empty((n, P), np.float32)
    actions = np.empty((n, A), np.float32)
    episode = np.empty(n, np.int32)
    step = np.empty(n, np.int32)
    source_index = np.empty(n, np.int64)
    local = {e: i for i, e in enumerate(episodes)}
    for i in tqdm(range(n), desc=f"import {ds.name}/{split}", unit="frame", disable=not progress):
        item = src[i]
        img = np.concatenate([_hwc_uint8(item[key]) for key in ds.cameras], axis=1)  # the views side by side
        if img.shape != (H, W, 3):
            raise ValueError(f"{ds.name}: frame {i} of {list(ds.cameras)} is {img.shape}, info.json says {(H, W, 3)}")
        img_ds[i] = img
        proprio[i] = np.asarray(item[ds.state_key], dtype=np.float32)
        actions[i] = np.asarray(item[ds.action_key], dtype=np.float32)
        ep = int(item["episode_index"])
        episode[i] = local[ep]
        step[i] = int(item["frame_index"])
        source_index[i] = int(item["index"])
    return proprio, actions, episode, step, source_index


def _check_finite(ds: RealDataset, episodes: list[int], episode: np.ndarray, proprio: np.ndarray,
                  actions: np.ndarray) -> None:  # fmt: skip
    """Fail naming the first frame (and its LeRobot episode) whose state or action is not finite."""
    for name, arr in (("proprio", proprio), ("actions", actions)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{ds.name}: {name} of frame {j} (episode {episodes[episode[j]]}) is not finite")


def _split_attrs(ds: RealDataset, split: str, episodes: list[int], facts: dict[str, Any]) -> dict[str, Any]:
    """The demos file's attributes; ``lerobot`` records the dataset, keys, names, fps and split."""
    H, W, _ = facts["image_shape"]
    record = {**facts, "name": ds.name, "split": split, "episodes": episodes, "entry": ds.to_dict()}
    return {
        "task": ds.name,
        "source": "lerobot",
        "split": split,
        "camera": ",".join(ds.cameras),
        "views": len(ds.cameras),
        "image_size": np.asarray([H, W], np.int64),
        "n_episodes": len(episodes),
        "fps": facts["fps"],
        "lerobot": json.dumps(record, sort_keys=True),
        "afa_version": afa.__version__,
    }


def _copy_masks(src: Any, dst: Any, source_index: np.ndarray, hw: tuple[int, int]) -> None:
    """Masks of the imported frames, looked up by LeRobot's global frame index in the masks file."""
    index = src["index"][:]
    pos = {int(v): k for k, v in enumerate(index)}
    missing = [int(v) for v in source_index if int(v) not in pos]
    if missing:
        raise ValueError(f"{MASKS_FILE} has no mask for frames {missing[:5]} (of {len(missing)})")
    masks = src["masks"]
    if tuple(masks.shape[1:]) != tuple(hw):
        raise ValueError(f"{MASKS_FILE}: masks are {tuple(masks.shape[1:])}, the camera is {tuple(hw)}")
    for i, v in enumerate(source_index):
        dst[i] = masks[pos[int(v)]]


def read_record(demos_path: str | os.PathLike) -> dict[str, Any]:
    """The ``lerobot`` attribute of an imported demos file."""
    attrs = demos_file.read_attrs(demos_path)
    if "lerobot" not in attrs:
        raise ValueError(f"{demos_path} was not imported from a LeRobot dataset (no 'lerobot' attribute)")
    return json.loads(attrs["lerobot"])
