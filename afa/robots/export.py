"""Stage ``lerobot_export``: a task's simulated demos (``results/demos/{task}.h5``) as a LeRobot dataset.

``results/lerobot/{task}/`` is written through LeRobot's own writer (``LeRobotDataset.create`` /
``add_frame`` / ``save_episode`` / ``finalize``), format v3.0, so LeRobot's tools and training scripts
open it:

- ``observation.image``: the policy's camera as AV1 video, upright as the pipeline renders it. The
  encoder is SVT-AV1 at preset 8, CRF 20 rather than LeRobot's default (preset 12 -> 10, CRF 30): on
  48-pixel MetaWorld frames the default left 30 of 59 predicted frames closer to the previous frame
  than to their own (the codec skips small motion), preset 8 / CRF 20 left 1, with a mean absolute
  error of 3.4 (of 255) against 3.9 (tests/lerobot/test_export.py checks both properties);
- ``observation.state``: the proprioception (hand x, y, z and gripper: ``raw_obs[:4]``, what LeRobot's
  MetaWorld wrapper calls ``agent_pos``), float32, exactly;
- ``action``: the expert's (dx, dy, dz, grip) in [-1, 1], float32, exactly;
- ``afa_masks.h5`` beside it: the simulator's segmentation masks (uint8 (N, H, W), 0 scene, 1 robot,
  2 object) with LeRobot's global frame ``index``, ``episode_index`` and ``frame_index`` of each, lossless
  (a label image must not go through a video codec).

LeRobot's MetaWorld wrapper (``lerobot-eval --env.type=metaworld``) renders ``corner2`` at 480x480 rotated
by 180 degrees, as the pipeline does: demos rendered with ``camera: corner2`` have the same image and state
meaning as that wrapper, at its control rate of 80 steps per second (``fps``).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from afa.core.sched import keep_scheduling
from afa.io import atomic_path, plain_attrs, require_file
from afa.io import demos as demos_file
from afa.robots.source import MASKS_FILE

__all__ = ["export_demos", "IMAGE_KEY", "METAWORLD_FPS"]

log = logging.getLogger("afa.robots")

IMAGE_KEY = "observation.image"
STATE_NAMES = ("hand_x", "hand_y", "hand_z", "gripper")
ACTION_NAMES = ("dx", "dy", "dz", "grip")
#: MetaWorld's control rate: frame_skip 5 x timestep 2.5 ms (LeRobot's MetaworldEnv.fps is 80 as well).
METAWORLD_FPS = 80


def export_demos(
    demos_path: str | os.PathLike,
    out_dir: str | os.PathLike,
    repo_id: str | None = None,
    fps: int = METAWORLD_FPS,
    preset: int | None = 8,
    crf: int | None = 20,
    progress: bool = True,
) -> dict[str, Any]:
    """Write every episode of a demos file as a LeRobot dataset at ``out_dir`` (replaced atomically).

    Args:
        demos_path: ``results/demos/{task}.h5`` (``afa.sim.demos`` layout).
        out_dir: the dataset's root, ``results/lerobot/{task}``.
        repo_id: the id recorded in the dataset (default ``afa/{task}``).
        fps: frames per second of the recording (MetaWorld: 80).
        preset, crf: SVT-AV1 speed preset and quality (None: LeRobot's defaults).

    Returns:
        Stats: task, repo_id, n_episodes, n_frames, seconds.
    """
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    demos_path = require_file(demos_path, "the `demos` rule (afa.sim.demos.generate_demos)")
    out_dir = Path(out_dir)
    encoder = {k: v for k, v in (("preset", preset), ("crf", crf)) if v is not None}
    t0 = time.perf_counter()
    with demos_file.open_demos(demos_path) as f:
        _check_demos(f, demos_path)
        attrs = plain_attrs(f.attrs)
        task = str(attrs.get("task") or demos_path.stem)
        repo_id = repo_id or f"afa/{task}"
        images = f["images"]
        n, H, W, _ = images.shape
        P, A = f["proprio"].shape[1], f["actions"].shape[1]
        proprio, actions, episode = f["proprio"][:], f["actions"][:], f["episode"][:]
        masks = f["masks"] if "masks" in f else None
        features = _lerobot_features(H, W, P, A)
        tmp = _temporary_root(out_dir)
        try:
            with keep_scheduling():  # SVT-AV1 leaves the thread real-time as root (afa.core.sched)
                ds = LeRobotDataset.create(repo_id, fps=int(fps), features=features, root=tmp, robot_type="sawyer",
                                           use_videos=True, rgb_encoder=RGBEncoderConfig(**encoder))
                bounds = _episode_bounds(episode, n)
                _add_episodes(ds, bounds, images, proprio, actions, task, progress)
                ds.finalize()
            if masks is not None:
                _write_masks(tmp / MASKS_FILE, masks, bounds, attrs)
            _write_source(tmp, demos_path, attrs)
            if out_dir.exists():
                shutil.rmtree(out_dir)
            os.replace(tmp, out_dir)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp)
    stats = {"task": task, "repo_id": repo_id, "n_episodes": len(bounds), "n_frames": int(n),
             "seconds": round(time.perf_counter() - t0, 2)}
    log.info("export %s", stats)
    return stats


def _check_demos(f: Any, demos_path: Path) -> None:
    """Fail with the file name unless ``f`` holds the datasets of a demos file."""
    for key in ("images", "proprio", "actions", "episode"):
        if key not in f:
            raise ValueError(f"{demos_path} has no dataset {key!r}; is it a demos file?")


def _temporary_root(out_dir: Path) -> Path:
    """A free name beside ``out_dir`` for the dataset being written (renamed onto ``out_dir`` at the end)."""
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    tmp.rmdir()  # LeRobot creates the root itself
    return tmp


def _write_source(root: Path, demos_path: Path, attrs: dict[str, Any]) -> None:
    """``meta/afa_source.json``: the demos file the dataset came from and its attributes."""
    with open(root / "meta" / "afa_source.json", "w") as fh:
        json.dump({"demos": str(demos_path), "attrs": attrs}, fh, sort_keys=True, indent=1, default=str)


def _lerobot_features(H: int, W: int, P: int, A: int) -> dict[str, Any]:
    """LeRobot's feature spec of the dataset: the camera as video, the proprioception and the action."""
    return {
        IMAGE_KEY: {"dtype": "video", "shape": (H, W, 3), "names": ["height", "width", "channels"]},
        "observation.state": {"dtype": "float32", "shape": (P,),
                              "names": list(STATE_NAMES) if P == 4 else [f"state_{i}" for i in range(P)]},
        "action": {"dtype": "float32", "shape": (A,),
                   "names": list(ACTION_NAMES) if A == 4 else [f"action_{i}" for i in range(A)]},
    }  # fmt: skip


def _episode_bounds(episode: np.ndarray, n: int) -> list[tuple[int, int]]:
    """(start, end) frame of every episode: the runs of equal ``episode`` ids, in file order."""
    starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]])
    return list(zip(starts, [*starts[1:], n]))


def _add_episodes(ds: Any, bounds: list[tuple[int, int]], images: Any, proprio: np.ndarray, actions: np.ndarray,
                  task: str, progress: bool) -> None:  # fmt: skip
    """Every frame through LeRobot's ``add_frame``, one ``save_episode`` per episode."""
    from tqdm.auto import tqdm

    for s, e in tqdm(bounds, desc=f"export {task}", unit="episode", disable=not progress):
        for i in range(s, e):
            ds.add_frame({IMAGE_KEY: images[i], "observation.state": proprio[i],
                          "action": actions[i], "task": task})  # fmt: skip
        ds.save_episode()


def _write_masks(path: Path, masks: Any, bounds: list[tuple[int, int]], attrs: dict[str, Any]) -> None:
    import h5py

    n = masks.shape[0]
    episode_index = np.concatenate([np.full(e - s, k, np.int64) for k, (s, e) in enumerate(bounds)])
    frame_index = np.concatenate([np.arange(e - s, dtype=np.int64) for s, e in bounds])
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.create_dataset("masks", data=masks[:], chunks=(1, *masks.shape[1:]), compression="gzip")
        f.create_dataset("index", data=np.arange(n, dtype=np.int64))
        f.create_dataset("episode_index", data=episode_index)
        f.create_dataset("frame_index", data=frame_index)
        f.attrs["mask_labels"] = attrs.get("mask_labels", json.dumps({"0": "scene", "1": "robot", "2": "object"}))
        f.attrs["image_key"] = IMAGE_KEY
