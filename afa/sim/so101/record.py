"""Demonstrations of the twin recorded as ``lerobot-record`` records a real SO-101, and the expert's success rate.

``record_demos`` writes a LeRobot v3.0 dataset through LeRobot's own ``LeRobotDataset`` writer:
``observation.state`` and ``action`` are the six joints named as LeRobot's ``so101_follower`` names them
(``shoulder_pan.pos`` ... ``gripper.pos``; measured positions and the expert's targets, in the follower's
units), ``observation.images.top`` and ``observation.images.wrist`` are videos, ``fps`` is the twin's 10 and
every frame carries the task string. ``afa_masks.h5`` beside it holds the top camera's simulator masks in the
layout of ``afa.robots.export`` (``masks``: 0 scene, 1 robot, 2 object = box and can; ``masks_fine``: 2 box,
3 can, 4 distractor), keyed by LeRobot's global frame index. Only episodes the expert completes (score 1)
are kept, as a demonstrator discards failed takes; the layouts are those of ``DEMO_SEED``.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from afa.core.utils import stable_hash
from afa.io import atomic_path
from afa.sim.so101.assets import JOINTS

__all__ = ["TASK", "CAMERA_KEYS", "VIEWS", "DEMO_SEED", "SETTLE_STEPS", "run_expert", "record_demos", "expert_success"]

log = logging.getLogger("afa.sim.so101")
TASK = "pick up the blue box and place it in the tin can"
CAMERA_KEYS = {"top": "observation.images.top", "wrist": "observation.images.wrist"}
#: ``twin.camera`` -> the cameras a policy sees, in the order their views are placed side by side.
VIEWS = {"top": ("top",), "wrist": ("wrist",), "both": ("top", "wrist")}
#: The seed of the demonstrations' layouts (evaluation rollouts use the policies' seeds 0, 1, ...).
DEMO_SEED = 1000
SETTLE_STEPS = 3
_COARSE = np.array([0, 1, 2, 2, 0], np.uint8)  # fine labels -> the demos' (box and can are the object)


def run_expert(sim: Any, layout: Any, max_steps: int, on_step: Any = None, noise_deg: float = 0.0,
               rng: np.random.Generator | None = None) -> tuple[float, int]:
    """One expert episode from ``layout``: (score, steps). ``on_step(sim, action)`` runs before each step.

    ``noise_deg`` > 0: the arm executes the expert's targets plus Gaussian noise of that standard deviation
    (degrees, the five arm joints; drawn from ``rng``), while ``on_step`` receives the clean targets. The
    recorded labels are then the expert's corrections from states off its own path (DART, Laskey et al.
    2017): the expert is a function of the state, so it labels any state a policy drifts into.
    """
    from afa.sim.so101.expert import Expert

    sim.reset(layout)
    expert = Expert(sim)
    settle = 0
    for _ in range(max_steps):
        action = expert.act()
        if on_step is not None:
            on_step(sim, action)
        if noise_deg > 0 and not expert.done:
            action = action + np.concatenate([rng.normal(0.0, noise_deg, 5), [0.0]])
        sim.step(action)
        settle += expert.done
        if settle >= SETTLE_STEPS:
            break
    return sim.score(), sim.t


def expert_success(n: int = 100, domain: str = "id", seed: int = 0, max_steps: int = 80,
                   noise_deg: float = 0.0) -> dict[str, Any]:
    """The expert's score on ``n`` random layouts (no rendering): mean, successes, steps per episode."""
    from afa.sim.so101.env import TwinSim
    from afa.sim.so101.layout import sample_layout

    sim = TwinSim()
    scores, steps = [], []
    t0 = time.perf_counter()
    for r in range(n):
        rng = np.random.default_rng(stable_hash("twin-demo-noise", seed, r))
        s, k = run_expert(sim, sample_layout(domain, seed, r), max_steps, noise_deg=noise_deg, rng=rng)
        scores.append(s)
        steps.append(k)
    return {"n": n, "domain": domain, "seed": seed, "success_rate": float(np.mean(np.asarray(scores) == 1.0)),
            "mean_score": float(np.mean(scores)), "mean_steps": float(np.mean(steps)),
            "failures": [r for r, s in enumerate(scores) if s < 1.0],
            "seconds": round(time.perf_counter() - t0, 1)}


def _features(h: int, w: int, cameras: tuple[str, ...], video: bool = True) -> dict[str, Any]:
    names = [f"{j}.pos" for j in JOINTS]
    kind = "video" if video else "image"
    feats = {CAMERA_KEYS[c]: {"dtype": kind, "shape": (h, w, 3), "names": ["height", "width", "channels"]}
             for c in cameras}
    feats["observation.state"] = {"dtype": "float32", "shape": (6,), "names": names}
    feats["action"] = {"dtype": "float32", "shape": (6,), "names": names}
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
        f.attrs["mask_labels_fine"] = json.dumps({"0": "scene", "1": "robot", "2": "box", "3": "can",
                                                  "4": "distractor"})
        f.attrs["image_key"] = CAMERA_KEYS["top"]


def _save_episode(ds: Any, frames: list[tuple], cameras: tuple[str, ...], episode: int, fine: list,
                  ep_index: list, frame_index: list) -> None:
    """One kept episode through LeRobot's ``add_frame`` / ``save_episode``; its masks and indices appended."""
    for t, (imgs, state, action, mask) in enumerate(frames):
        ds.add_frame({**{CAMERA_KEYS[c]: imgs[c] for c in cameras}, "observation.state": state,
                      "action": action, "task": TASK})  # fmt: skip
        fine.append(mask)
        ep_index.append(episode)
        frame_index.append(t)
    ds.save_episode()


def record_demos(root: str | os.PathLike, n_episodes: int = 60, height: int = 224, width: int = 224,
                 max_steps: int = 80, max_tries: int | None = None, cameras: tuple[str, ...] = ("top", "wrist"),
                 repo_id: str = "local/so101_twin", crf: int = 30, preset: int = 8,
                 noise_deg: float = 0.0, video: bool = True) -> dict[str, Any]:
    """Record ``n_episodes`` successful expert episodes into a LeRobot dataset at ``root`` (replaced atomically).

    ``noise_deg``: executed-action noise of :func:`run_expert` (the dataset's ``action`` is the clean target;
    ``observation.state`` the perturbed arm's), seeded per layout.
    ``video``: the cameras as AV1 videos (``crf``, ``preset``; lerobot-record's default) or, False, as lossless
    PNG frames (lerobot-record's ``--dataset.video=false``): the frames a policy trains on are then the frames
    the twin renders when it is deployed (frozen CNN features of clean renders change by more after the codec
    than between layouts: README "SO-101 twin").

    Returns stats: episodes, frames, tries, layout rollouts kept, seconds.
    """
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from afa.sim.so101.env import FPS, TwinSim
    from afa.sim.so101.layout import sample_layout

    root = Path(root)
    tmp = root.with_name(f".{root.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    t0 = time.perf_counter()
    codec = {"rgb_encoder": RGBEncoderConfig(preset=preset, crf=crf)} if video else {}
    ds = LeRobotDataset.create(repo_id, fps=FPS, features=_features(height, width, cameras, video), root=tmp,
                               robot_type="so101_follower", use_videos=video, **codec)
    sim = TwinSim(height, width)
    fine, ep_index, frame_index, kept = [], [], [], []
    max_tries = max_tries or 3 * n_episodes
    tries = 0
    while len(kept) < n_episodes:
        if tries >= max_tries:
            raise RuntimeError(f"the expert completed {len(kept)} of {tries} episodes; {n_episodes} needed")
        frames: list[tuple] = []

        def grab(s: Any, action: np.ndarray, frames: list = frames) -> None:
            imgs = {c: s.render(c) for c in cameras}
            frames.append((imgs, s.joints.astype(np.float32), np.asarray(action, np.float32), s.masks("top")))

        rng = np.random.default_rng(stable_hash("twin-demo-noise", DEMO_SEED, tries))
        score, _ = run_expert(sim, sample_layout("id", DEMO_SEED, tries), max_steps, grab, noise_deg, rng)
        tries += 1
        if score < 1.0:
            ds.clear_episode_buffer()
            continue
        _save_episode(ds, frames, cameras, len(kept), fine, ep_index, frame_index)
        kept.append(tries - 1)
    ds.finalize()
    sim.close()
    _write_masks(tmp / "afa_masks.h5", fine, ep_index, frame_index)
    stats = {"episodes": len(kept), "frames": len(fine), "tries": tries, "noise_deg": noise_deg, "video": video,
             "layout_rollouts": kept,
             "seconds": round(time.perf_counter() - t0, 1)}
    with atomic_path(tmp / "afa_twin.json") as p:
        Path(p).write_text(json.dumps(stats, indent=1))
    shutil.rmtree(root, ignore_errors=True)
    os.replace(tmp, root)
    return stats


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(prog="python -m afa.sim.so101.record", description="The twin expert's success rate")
    p.add_argument("--n", type=int, default=100)
    p.add_argument("--domain", default="id")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise-deg", type=float, default=0.0, help="executed-action noise (degrees), as in recording")
    a = p.parse_args()
    print(json.dumps(expert_success(a.n, a.domain, a.seed, noise_deg=a.noise_deg)))
