"""Demonstrations of the pushing twin recorded through LeRobot's ``LeRobotDataset``, and the expert's success rate.

``record_demos`` writes a LeRobot v3.0 dataset as the SO-101 twin's ``afa.sim.so101.record`` does:
``observation.state`` and ``action`` are the seven joints named as the arm's model names them
(``lbr_iiwa_joint_1.pos`` ... ``lbr_iiwa_joint_7.pos``; measured positions and the expert's targets, in
degrees), ``observation.images.top`` and ``observation.images.front`` are the two cameras (lossless PNG frames
by default, as the SO-101 twin's ``twin.video: false``; AV1 videos with ``video=True``), ``fps`` is the twin's
10, every frame carries the task string and ``robot_type`` is ``kuka_iiwa14``. ``afa_masks.h5`` beside it
holds the top camera's simulator masks (``masks``: 0 scene, 1 robot, 2 object = block and target;
``masks_fine``: 2 block, 3 target, 4 distractor), keyed by LeRobot's global frame index. Only episodes the
expert completes are kept; the layouts are those of ``DEMO_SEED``.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from afa.io import atomic_path
from afa.sim.kuka.assets import JOINTS

__all__ = ["TASK", "ROBOT_TYPE", "CAMERA_KEYS", "VIEWS", "DEMO_SEED", "MAX_STEPS", "run_expert", "expert_success",
           "record_demos"]

TASK = "push the red block onto the green target"
ROBOT_TYPE = "kuka_iiwa14"
CAMERA_KEYS = {"top": "observation.images.top", "front": "observation.images.front"}
#: ``kuka.camera`` -> the cameras a policy sees, in the order their views are placed side by side.
VIEWS = {"top": ("top",), "front": ("front",), "both": ("top", "front")}
#: The seed of the demonstrations' layouts (evaluation episodes use the policies' seeds 0, 1, ...).
DEMO_SEED = 1000
MAX_STEPS = 150
SETTLE_STEPS = 3
_COARSE = np.array([0, 1, 2, 2, 0], np.uint8)  # fine labels -> the demos' (block and target are the object)


def run_expert(sim: Any, layout: Any, max_steps: int = MAX_STEPS, on_step: Any = None) -> tuple[float, int]:
    """One expert episode from ``layout``: (score, steps). ``on_step(sim, action)`` runs before each step.

    The episode ends ``SETTLE_STEPS`` steps after the expert is done (the block at rest), or at ``max_steps``.
    """
    from afa.sim.kuka.expert import Expert

    sim.reset(layout)
    expert = Expert(sim)
    settle = 0
    for _ in range(max_steps):
        action = expert.act()
        if on_step is not None:
            on_step(sim, action)
        sim.step(action)
        settle = settle + 1 if expert.done else 0
        if settle >= SETTLE_STEPS:
            break
    return sim.score(), sim.t


def expert_success(n: int = 100, domain: str = "id", seed: int = 0, max_steps: int = MAX_STEPS) -> dict[str, Any]:
    """The expert's success on ``n`` random layouts (no rendering): rate, steps per episode, failures."""
    from afa.sim.kuka.env import KukaSim
    from afa.sim.kuka.layout import sample_layout

    sim = KukaSim()
    scores, steps = [], []
    t0 = time.perf_counter()
    for r in range(n):
        s, k = run_expert(sim, sample_layout(domain, seed, r), max_steps)
        scores.append(s)
        steps.append(k)
    return {"n": n, "domain": domain, "seed": seed, "successes": int(np.sum(scores)),
            "success_rate": float(np.mean(scores)), "mean_steps": float(np.mean(steps)),
            "failures": [r for r, s in enumerate(scores) if s < 1.0], "seconds": round(time.perf_counter() - t0, 1)}


def dataset_features(h: int, w: int, cameras: tuple[str, ...], video: bool = False) -> dict[str, Any]:
    """LeRobot features of the recording: the cameras, ``observation.state`` and ``action`` (7 joints)."""
    names = [f"{j}.pos" for j in JOINTS]
    kind = "video" if video else "image"
    feats = {CAMERA_KEYS[c]: {"dtype": kind, "shape": (h, w, 3), "names": ["height", "width", "channels"]}
             for c in cameras}
    feats["observation.state"] = {"dtype": "float32", "shape": (len(JOINTS),), "names": names}
    feats["action"] = {"dtype": "float32", "shape": (len(JOINTS),), "names": names}
    return feats


def _write_masks(path: Path, fine: list[np.ndarray], ep_index: list[int], frame_index: list[int]) -> None:
    """``afa_masks.h5`` in ``afa.robots.export``'s layout (``masks``, ``index``, ...) plus ``masks_fine``."""
    import h5py

    fine_arr = np.stack(fine)
    chunks = (1, *fine_arr.shape[1:])
    with h5py.File(path, "w") as f:
        f.create_dataset("masks", data=_COARSE[fine_arr], chunks=chunks, compression="gzip")
        f.create_dataset("masks_fine", data=fine_arr, chunks=chunks, compression="gzip")
        f.create_dataset("index", data=np.arange(len(fine_arr), dtype=np.int64))
        f.create_dataset("episode_index", data=np.asarray(ep_index, np.int64))
        f.create_dataset("frame_index", data=np.asarray(frame_index, np.int64))
        f.attrs["mask_labels"] = json.dumps({"0": "scene", "1": "robot", "2": "object"})
        f.attrs["mask_labels_fine"] = json.dumps({"0": "scene", "1": "robot", "2": "block", "3": "target",
                                                  "4": "distractor"})
        f.attrs["image_key"] = CAMERA_KEYS["top"]


def record_demos(root: str | os.PathLike, n_episodes: int = 60, height: int = 224, width: int = 224,
                 max_steps: int = MAX_STEPS, max_tries: int | None = None,
                 cameras: tuple[str, ...] = ("top", "front"), repo_id: str = "local/kuka_push",
                 video: bool = False) -> dict[str, Any]:
    """Record ``n_episodes`` successful expert episodes into a LeRobot dataset at ``root`` (replaced atomically).

    Returns stats: episodes, frames, tries, layout episodes kept, seconds.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from afa.sim.kuka.env import FPS, KukaSim
    from afa.sim.kuka.layout import sample_layout

    root = Path(root)
    tmp = root.with_name(f".{root.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    t0 = time.perf_counter()
    ds = LeRobotDataset.create(repo_id, fps=FPS, features=dataset_features(height, width, cameras, video), root=tmp,
                               robot_type=ROBOT_TYPE, use_videos=video)
    sim = KukaSim(height, width)
    fine: list[np.ndarray] = []
    ep_index: list[int] = []
    frame_index: list[int] = []
    kept: list[int] = []
    max_tries = max_tries or 3 * n_episodes
    tries = 0
    try:
        while len(kept) < n_episodes:
            if tries >= max_tries:
                raise RuntimeError(f"the expert completed {len(kept)} of {tries} episodes; {n_episodes} needed")
            frames: list[tuple] = []

            def grab(s: Any, action: np.ndarray, frames: list = frames) -> None:
                frames.append(({c: s.render(c) for c in cameras}, s.joints.astype(np.float32),
                               np.asarray(action, np.float32), s.masks("top")))

            score, _ = run_expert(sim, sample_layout("id", DEMO_SEED, tries), max_steps, grab)
            tries += 1
            if score < 1.0:
                continue
            for t, (imgs, state, action, mask) in enumerate(frames):
                ds.add_frame({**{CAMERA_KEYS[c]: imgs[c] for c in cameras}, "observation.state": state,
                              "action": action, "task": TASK})
                fine.append(mask)
                ep_index.append(len(kept))
                frame_index.append(t)
            ds.save_episode()
            kept.append(tries - 1)
        ds.finalize()
    finally:
        sim.close()
    _write_masks(tmp / "afa_masks.h5", fine, ep_index, frame_index)
    stats = {"episodes": len(kept), "frames": len(fine), "tries": tries, "video": video, "layout_episodes": kept,
             "seconds": round(time.perf_counter() - t0, 1)}
    with atomic_path(tmp / "afa_kuka.json") as p:
        Path(p).write_text(json.dumps(stats, indent=1))
    shutil.rmtree(root, ignore_errors=True)
    os.replace(tmp, root)
    return stats


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(prog="python -m afa.sim.kuka.record", description="The pushing expert's success rate")
    p.add_argument("--n", type=int, default=100)
    p.add_argument("--domain", default="id")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    print(json.dumps(expert_success(a.n, a.domain, a.seed)))
