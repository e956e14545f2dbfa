"""Stage ``analysis_frames``: expert-driven frames of every domain with the simulator's masks.

Rollout ``i`` of domain ``d`` uses the evaluation layout ``(task, "eval", i)`` and the scene of ``(d, i)``
(the same as evaluation rollout ``i`` of seed 0: ``eval_layout_index(0, i) == i``); the scripted expert drives the arm, so the frames cover the whole
task whatever the policies do. Domain ``demo`` replays training layouts ``(task, "train", i)`` in the
unperturbed scene, as in the demonstrations. Frames are taken at evenly spaced steps of ``max_steps``.
Distractors are render-only, so rollout ``i`` of ``distractors`` shows the arm, the objects and the step of
rollout ``i`` of ``id`` with the distractors added: the pair of Fig. 1 (attention with and without them).
Every frame stores the distractor pixels beside the simulator's labels.
The file's layout, writer and reader are :mod:`afa.io.frames`.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from afa import __version__
from afa.io import frames as frames_file

__all__ = ["make_analysis_frames"]

log = logging.getLogger(__name__)

_FIELDS = (
    "images", "masks", "distractors", "proprio", "domain", "split", "rollout", "step", "solved", "object_px", "scene",
)  # fmt: skip


def _scene(domain: str, task: str, r: int) -> Any:
    """The scene of evaluation rollout ``r`` of seed 0 (analysis frames use seed 0's scenes for every policy)."""
    from afa.sim.metaworld import sample_scene

    return sample_scene(domain, task, 0, r)


def _record_rollout(env: Any, rec: dict[str, list[Any]], domain: str, r: int, k: int, max_steps: int) -> None:
    """Run the expert in rollout ``r`` of ``domain``, keeping ``k`` frames evenly spaced over ``max_steps``.

    The expert stops at the last kept frame: the steps after it would render frames that nothing keeps.
    """
    split = "train" if domain == "demo" else "eval"
    env.reset(split, r)
    scene = None if domain in ("demo", "id") else _scene(domain, env.cfg.task, r)
    if scene is not None:
        env.apply_scene(scene)
    scene_json = "{}" if scene is None else json.dumps(scene.to_dict(), sort_keys=True, default=str)
    take = set(np.unique(np.linspace(0, max_steps - 1, k).round().astype(int)).tolist())
    solved = False
    last = max(take)  # no frame is kept after it: the expert stops there
    try:
        for t in range(last + 1):
            if t in take:
                image, mask, dmask = env.render_with_masks()  # dmask: distractor pixels (label 0 in mask)
                px = env.object_pixel()
                if not all(map(math.isfinite, px)):  # off-screen or unknown: the object mask's centroid
                    ys, xs = np.nonzero(mask == 2)
                    px = (float(xs.mean()), float(ys.mean())) if len(xs) else (math.nan, math.nan)
                for key, v in zip(_FIELDS, (image, mask, dmask, env.proprio(), domain, split, r, t, solved, px,
                                        scene_json)):
                    rec[key].append(v)
            if t < last:
                _, ok = env.step(env.expert_action())
                solved = solved or ok
    finally:
        if scene is not None:
            env.restore_scene()


def make_analysis_frames(
    env_cfg: Any,
    domains: Sequence[str],
    frames_per_domain: int,
    out_path: str | os.PathLike,
    n_rollouts: int | None = None,
    max_steps: int = 150,
    include_demo: bool = True,
) -> None:
    """Record expert-driven frames with simulator masks under every domain's scenes.

    Args:
        env_cfg: an ``afa.sim.metaworld.EnvConfig``.
        domains: evaluation domains (``afa.sim.metaworld.perturb.DOMAINS``).
        frames_per_domain: frames kept per domain (split evenly over the rollouts).
        out_path: the HDF5 file to write (:mod:`afa.io.frames`).
        n_rollouts: rollouts (layouts/scenes) per domain; default ``ceil(frames_per_domain / 8)`` (at most 8
            frames of a rollout, so that few frames still cover the whole task).
        max_steps: length of each expert rollout (config ``analysis.max_steps``).
        include_demo: also record domain ``demo``.
    """
    from afa.sim.metaworld import VisuomotorEnv

    if n_rollouts is None:
        n_rollouts = math.ceil(frames_per_domain / 8)
    if frames_per_domain < 1 or n_rollouts < 1 or max_steps < 1:
        raise ValueError("frames_per_domain, n_rollouts and max_steps must be >= 1")
    all_domains = (["demo"] if include_demo else []) + [d for d in domains if d != "demo"]
    per_rollout = [frames_per_domain // n_rollouts + (1 if r < frames_per_domain % n_rollouts else 0)
                   for r in range(n_rollouts)]  # fmt: skip
    rec: dict[str, list[Any]] = {k: [] for k in _FIELDS}
    with VisuomotorEnv(env_cfg) as env:
        for domain in all_domains:
            for r, k in enumerate(per_rollout):
                if k:
                    _record_rollout(env, rec, domain, r, k, max_steps)
            log.info("analysis frames: %s %s: %d frames", env_cfg.task, domain, sum(per_rollout))
    cfg = env_cfg.to_dict() if hasattr(env_cfg, "to_dict") else dict(vars(env_cfg))
    frames_file.write_frames(out_path, rec, dict(
        task=env_cfg.task, camera=env_cfg.camera, image_size=int(env_cfg.image_size), domains=json.dumps(all_domains),
        frames_per_domain=int(frames_per_domain), n_rollouts=int(n_rollouts), max_steps=int(max_steps),
        env_config=json.dumps(cfg, sort_keys=True), afa_version=__version__,
    ))  # fmt: skip
