"""Demonstrations of any tabletop world, recorded as ``lerobot-record`` records a real arm, and its expert's
success rate.

``run_expert`` runs a world's scripted expert for one episode. The one settle rule: the episode ends once the
expert has reported ``done`` for ``settle_steps`` consecutive steps (a done that is taken back, as the pushing
expert's is when the block drifts off, restarts the count), or at ``max_steps``. ``on_step(sim, action,
expert)`` runs before each step: the recorder grabs its frames there, ``afa.robots.twin_state`` its expert
phases, the attention figure its scene frames.

``record_demos`` writes a LeRobot v3.0 dataset through LeRobot's own ``LeRobotDataset`` writer:
``observation.state`` and ``action`` are the world's joints named ``{joint}.pos`` (measured positions and the
expert's targets), ``observation.images.{camera}`` the cameras (AV1 videos, or with ``video=False`` lossless
PNG frames), ``fps`` the world's, every frame carries the task string and ``robot_type`` is the world's.
``afa_masks.h5`` beside it holds the first camera's simulator masks in the layout of ``afa.robots.export``
(``masks``: 0 scene, 1 robot, 2 object; ``masks_fine``: the world's labels), keyed by LeRobot's global frame
index, and ``afa_twin.json`` the recording's stats (``layout_rollouts``: the layouts kept). Only episodes the
expert completes (score 1) are kept, as a demonstrator discards failed takes; the layouts are those of the
world's ``demo_seed``. The dataset is written beside ``root`` and moved in place at the end; the simulator is
closed whatever happens.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from afa.core.sched import keep_scheduling
from afa.core.utils import stable_hash
from afa.io import atomic_path
from afa.sim.tabletop.world import World

__all__ = ["run_expert", "expert_success", "dataset_features", "record_demos", "STATS_FILE"]

STATS_FILE = "afa_twin.json"


def run_expert(world: World, sim: Any, layout: Any, max_steps: int, on_step: Any = None, noise_deg: float = 0.0,
               rng: np.random.Generator | None = None) -> tuple[float, int]:
    """One expert episode from ``layout``: (score, steps); ``on_step(sim, action, expert)`` before each step.

    ``noise_deg`` > 0: the arm executes the expert's targets plus Gaussian noise of that standard deviation
    (the world's ``noise_joints`` first joints, in its units; drawn from ``rng``) until the expert is done,
    while ``on_step`` receives the clean targets. The recorded labels are then the expert's corrections from
    states off its own path (DART, Laskey et al. 2017).
    """
    sim.reset(layout)
    expert = world.make_expert(sim)
    k = len(world.joints) if world.noise_joints is None else world.noise_joints
    settle = 0
    for _ in range(max_steps):
        action = expert.act()
        if on_step is not None:
            on_step(sim, action, expert)
        if noise_deg > 0 and not expert.done:
            noise = np.zeros(len(world.joints))
            noise[:k] = rng.normal(0.0, noise_deg, k)
            action = action + noise
        sim.step(action)
        settle = settle + 1 if expert.done else 0
        if settle >= world.settle_steps:
            break
    return sim.score(), sim.t


def _noise_rng(seed: int, rollout: int) -> np.random.Generator:
    return np.random.default_rng(stable_hash("twin-demo-noise", seed, rollout))


def expert_success(world: World, n: int = 100, domain: str = "id", seed: int = 0, max_steps: int | None = None,
                   noise_deg: float = 0.0) -> dict[str, Any]:
    """The expert's score on ``n`` random layouts (no rendering): rates, mean steps, the failed rollouts."""
    scores, steps = [], []
    t0 = time.perf_counter()
    with world.make_sim(224, 224) as sim:
        for r in range(n):
            s, k = run_expert(world, sim, world.sample_layout(domain, seed, r), max_steps or world.demo_max_steps,
                              noise_deg=noise_deg, rng=_noise_rng(seed, r))
            scores.append(s)
            steps.append(k)
    ok = np.asarray(scores) == 1.0
    return {"world": world.name, "n": n, "domain": domain, "seed": seed, "successes": int(ok.sum()),
            "success_rate": float(ok.mean()), "mean_score": float(np.mean(scores)),
            "mean_steps": float(np.mean(steps)), "failures": [r for r, s in enumerate(scores) if s < 1.0],
            "seconds": round(time.perf_counter() - t0, 1)}


def dataset_features(world: World, h: int, w: int, cameras: tuple[str, ...], video: bool) -> dict[str, Any]:
    """LeRobot features of a recording: the cameras, ``observation.state`` and ``action``."""
    names = [f"{j}.pos" for j in world.joints]
    kind = "video" if video else "image"
    feats = {world.camera_keys[c]: {"dtype": kind, "shape": (h, w, 3), "names": ["height", "width", "channels"]}
             for c in cameras}
    feats["observation.state"] = {"dtype": "float32", "shape": (len(names),), "names": names}
    feats["action"] = {"dtype": "float32", "shape": (len(names),), "names": names}
    return feats


def _write_masks(world: World, path: Path, fine: list[np.ndarray], ep_index: list[int],
                 frame_index: list[int]) -> None:
    """``afa_masks.h5`` in ``afa.robots.export``'s layout (``masks``, ``index``, ...) plus ``masks_fine``."""
    import h5py

    coarse = np.array([0, 1] + [2 if k in world.object_labels else 0 for k in range(2, len(world.mask_labels))],
                      np.uint8)
    fine_arr = np.stack(fine)
    chunks = (1, *fine_arr.shape[1:])
    with h5py.File(path, "w") as f:
        f.create_dataset("masks", data=coarse[fine_arr], chunks=chunks, compression="gzip")
        f.create_dataset("masks_fine", data=fine_arr, chunks=chunks, compression="gzip")
        f.create_dataset("index", data=np.arange(len(fine_arr), dtype=np.int64))
        f.create_dataset("episode_index", data=np.asarray(ep_index, np.int64))
        f.create_dataset("frame_index", data=np.asarray(frame_index, np.int64))
        f.attrs["mask_labels"] = json.dumps({"0": "scene", "1": "robot", "2": "object"})
        f.attrs["mask_labels_fine"] = json.dumps({str(k): v for k, v in world.mask_labels.items()})
        f.attrs["image_key"] = world.camera_keys[world.cameras[0]]


class _Takes:
    """The kept episodes' frames through LeRobot's ``add_frame`` / ``save_episode``, their masks beside."""

    def __init__(self, world: World, ds: Any, cameras: tuple[str, ...]):
        self.world, self.ds, self.cameras = world, ds, cameras
        self.fine: list[np.ndarray] = []
        self.ep_index: list[int] = []
        self.frame_index: list[int] = []
        self.kept: list[int] = []
        self.frames: list[tuple] = []

    def grab(self, sim: Any, action: np.ndarray, expert: Any = None) -> None:
        imgs = {c: sim.render(c) for c in self.cameras}
        self.frames.append((imgs, sim.joints.astype(np.float32), np.asarray(action, np.float32),
                            sim.masks(self.world.cameras[0])))

    def keep(self, rollout: int) -> None:
        keys = self.world.camera_keys
        for t, (imgs, state, action, mask) in enumerate(self.frames):
            self.ds.add_frame({**{keys[c]: imgs[c] for c in self.cameras}, "observation.state": state,
                               "action": action, "task": self.world.task})
            self.fine.append(mask)
            self.ep_index.append(len(self.kept))
            self.frame_index.append(t)
        self.ds.save_episode()
        self.kept.append(rollout)


def record_demos(world: World, root: str | os.PathLike, n_episodes: int = 60, height: int = 224, width: int = 224,
                 max_steps: int | None = None, max_tries: int | None = None, cameras: tuple[str, ...] | None = None,
                 repo_id: str | None = None, crf: int = 30, preset: int = 8, noise_deg: float = 0.0,
                 video: bool = True) -> dict[str, Any]:
    """Record ``n_episodes`` successful expert episodes into a LeRobot dataset at ``root`` (replaced atomically).

    ``noise_deg``: executed-action noise of :func:`run_expert` (the dataset's ``action`` is the clean target,
    ``observation.state`` the perturbed arm's), seeded per layout. ``video``: the cameras as AV1 videos
    (``crf``, ``preset``; lerobot-record's default) or, False, as lossless PNG frames (lerobot-record's
    ``--dataset.video=false``). Returns the stats of ``afa_twin.json``: episodes, frames, tries, layouts kept.
    """
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    cameras = tuple(cameras or world.cameras)
    root = Path(root)
    tmp = root.with_name(f".{root.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    t0 = time.perf_counter()
    codec = {"rgb_encoder": RGBEncoderConfig(preset=preset, crf=crf)} if video else {}
    with keep_scheduling():  # SVT-AV1 leaves the thread real-time as root (afa.core.sched)
        ds = LeRobotDataset.create(repo_id or f"local/{world.dataset}", fps=world.fps, root=tmp, use_videos=video,
                                   features=dataset_features(world, height, width, cameras, video),
                                   robot_type=world.robot_type, **codec)
        takes = _Takes(world, ds, cameras)
        max_tries = max_tries or 3 * n_episodes
        tries = 0
        with world.make_sim(height, width) as sim:
            while len(takes.kept) < n_episodes:
                if tries >= max_tries:
                    raise RuntimeError(f"the {world.name} expert completed {len(takes.kept)} of {tries} episodes; "
                                       f"{n_episodes} needed")
                takes.frames = []
                layout = world.sample_layout("id", world.demo_seed, tries)
                score, _ = run_expert(world, sim, layout, max_steps or world.demo_max_steps, takes.grab, noise_deg,
                                      _noise_rng(world.demo_seed, tries))
                tries += 1
                if score < 1.0:
                    ds.clear_episode_buffer()
                    continue
                takes.keep(tries - 1)
            ds.finalize()
    _write_masks(world, tmp / "afa_masks.h5", takes.fine, takes.ep_index, takes.frame_index)
    stats = {"episodes": len(takes.kept), "frames": len(takes.fine), "tries": tries, "noise_deg": noise_deg,
             "video": video, "layout_rollouts": takes.kept, "seconds": round(time.perf_counter() - t0, 1)}
    with atomic_path(tmp / STATS_FILE) as p:
        Path(p).write_text(json.dumps(stats, indent=1))
    shutil.rmtree(root, ignore_errors=True)
    os.replace(tmp, root)
    return stats
