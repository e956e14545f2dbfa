"""Closed-loop evaluation on a simulated tabletop twin: one rollout loop for every world.

``evaluate_twin`` runs each policy checkpoint for ``n_rollouts`` rollouts per domain through the deploy path
itself: ``afa.robots.deploy.PolicyRunner`` (camera frame -> PVR -> pooling -> policy -> limits) and
``run_loop`` drive ``afa.robots.twin.TwinRobot`` as they drive a real arm. Rollout ``i`` of the policy trained
with seed ``s`` meets the scene ``world.sample_layout(domain, s, i)`` (every pooling meets the same scenes).
One CSV row per rollout, the world's ``columns`` (``rollout``, ``score`` and its own measures: the SO-101's
lifted / placed, the pushing twin's position and yaw errors). ``afa.robots.twin_table`` writes Table II.
"""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa.io import atomic_path

__all__ = ["evaluate_twin", "rollout", "frame_strip"]

log = logging.getLogger("afa.robots")


def rollout(world: Any, runner: Any, domain: str, seed: int, index: int, max_steps: int, keep_frames: bool = False,
            size: tuple[int, int] = (224, 224)) -> Any:
    """One closed-loop rollout of ``runner`` on the twin of ``world`` at (domain, seed, index); the robot after
    it (``result``, and with ``keep_frames`` its first camera's ``frames``). Simulated time: no pacing."""
    from afa.robots.deploy import run_loop
    from afa.robots.twin import make_robot

    robot = make_robot(world.name, domain, seed, index, cameras=runner.cameras, height=size[0], width=size[1])
    robot.keep_frames = keep_frames
    runner.check_robot(robot)
    run_loop(robot, runner, runner.fps, max_steps, clock=lambda: 0.0, sleep=lambda _s: None, echo=log.info)
    return robot


def evaluate_twin(world: Any, policy_paths: Sequence[str | os.PathLike], domains: Sequence[str], n_rollouts: int,
                  max_steps: int, out_csv: str | os.PathLike, weights_dir: str = "resources/weights",
                  strip_dir: str | os.PathLike | None = None, height: int = 224,
                  width: int = 224) -> list[dict[str, Any]]:
    """Closed-loop rollouts of every checkpoint in every domain; one CSV row per rollout (written atomically).

    ``world``: an ``afa.sim.tabletop.World`` or its name. With ``strip_dir``, the first rollout of the first
    checkpoint in each domain is saved as a frame strip ``{strip_dir}/{domain}.png`` (first camera, every
    ``world.strip_every``-th step). ``height``/``width``: the cameras' size, that of the recorded demonstrations.
    """
    from afa.policy import load_policy
    from afa.robots.deploy import PolicyRunner
    from afa.sim.tabletop import get_world

    world = get_world(world) if isinstance(world, str) else world
    if n_rollouts < 1 or max_steps < 1:
        raise ValueError(f"n_rollouts and max_steps must be >= 1, got {n_rollouts} and {max_steps}")
    rows = []
    for k, path in enumerate(policy_paths):
        runner = PolicyRunner.load(str(path), weights_dir=weights_dir)
        _, cfg = load_policy(str(path))
        seed = int(cfg.get("seed", 0))
        for domain in domains:
            for r in range(n_rollouts):
                strip = strip_dir is not None and k == 0 and r == 0
                robot = rollout(world, runner, domain, seed, r, max_steps, strip, (height, width))
                res = robot.result
                rows.append({"pvr": cfg["pvr"], "pooling": cfg["pooling"], "seed": seed, "domain": domain,
                             "rollout": r, "score": res["score"], **world.row(res), "steps": res["steps"]})
                log.info("%s", rows[-1])
                if strip:
                    frame_strip(robot.frames, Path(strip_dir) / f"{domain}.png",
                                f"{cfg['pooling']} {domain}: score {res['score']}", every=world.strip_every)
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=world.columns)
        w.writeheader()
        w.writerows(rows)
    return rows


def frame_strip(frames: Sequence[np.ndarray], out_png: str | os.PathLike, title: str = "", every: int = 6) -> None:
    """Every ``every``-th frame (and the last) side by side in one PNG."""
    from PIL import Image, ImageDraw

    if not frames:
        raise ValueError("frame_strip: no frames")
    idx = sorted(set(range(0, len(frames), every)) | {len(frames) - 1})
    strip = np.concatenate([np.asarray(frames[i]) for i in idx], axis=1)
    img = Image.fromarray(strip)
    if title:
        ImageDraw.Draw(img).text((4, 4), title, fill=(255, 255, 255))
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out_png) as tmp:
        img.save(tmp, format="PNG")
