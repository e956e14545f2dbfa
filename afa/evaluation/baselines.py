"""Closed-loop evaluation of LeRobot's own policies (ACT, Diffusion Policy) on the study's scenes.

The baseline meets exactly the scenes, layouts and rollout schedule of the PVR poolings
(:func:`afa.evaluation.lockstep.run_actor_rollouts`). Each rollout gets its own copy of the policy's
per-episode state (``policy.reset()``: ACT's action queue, Diffusion Policy's observation and action queues),
sharing the weights. The observation is built as ``lerobot-eval`` builds it (LeRobot's
``preprocess_observation`` of ``pixels`` and ``agent_pos``, i.e. ``observation.image`` as float CHW in [0, 1] and
``observation.state``), then goes through the checkpoint's own pre-processor; the action through its
post-processor. Diffusion Policy's sampling noise comes from torch's global generator, re-seeded before every
call from (seed, domain, rollout, step), so results do not depend on how rollouts share the slots.
"""

from __future__ import annotations

import copy
import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from afa.core.utils import stable_hash
from afa.evaluation.lockstep import run_actor_rollouts
from afa.io import rollouts as rollouts_file

__all__ = ["BaselineActor", "evaluate_baseline"]

log = logging.getLogger(__name__)


class BaselineActor:
    """Actions of a LeRobot policy for the active slots, one policy state per (domain, rollout)."""

    def __init__(self, policy: Any, pre: Any, post: Any, seed: int, task: str):
        self.policy, self.pre, self.post, self.seed, self.task = policy, pre, post, int(seed), task
        self.state: dict[tuple[str, int], list[Any]] = {}  # (domain, rollout) -> [policy copy, step]

    def _rollout(self, key: tuple[str, int]) -> list[Any]:
        if key not in self.state:
            p = copy.copy(self.policy)  # shares the modules; reset() gives the copy its own queues
            p.reset()
            self.state[key] = [p, 0]
        return self.state[key]

    def __call__(self, active: list[Any], t: dict[str, float]) -> np.ndarray:
        import torch
        from lerobot.envs.utils import preprocess_observation

        keys = {(s.result.domain, s.result.rollout) for s in active}
        for k in [k for k in self.state if k not in keys]:  # finished rollouts
            del self.state[k]
        out = []
        for s in active:
            key = (s.result.domain, s.result.rollout)
            entry = self._rollout(key)
            t0 = time.perf_counter()
            obs = preprocess_observation({"pixels": s.image, "agent_pos": s.proprio.astype(np.float32)})
            obs["task"] = [self.task]
            torch.manual_seed(stable_hash("baseline-noise", self.seed, key[0], key[1], entry[1]) % (2**63))
            with torch.inference_mode():
                action = self.post(entry[0].select_action(self.pre(obs)))
            entry[1] += 1
            t["policy"] += time.perf_counter() - t0
            out.append(action.reshape(-1).float().cpu().numpy())
        return np.stack(out)


def _check(meta: dict[str, Any], policy: Any, env_cfg: Any, path: Path) -> None:
    problems = []
    if meta.get("task") not in (None, env_cfg.task):
        problems.append(f"it was trained on task {meta['task']!r}, not {env_cfg.task!r}")
    feats = getattr(policy.config, "input_features", {}) or {}
    image = feats.get("observation.image")
    if image is not None and tuple(image.shape[-2:]) != (env_cfg.image_size, env_cfg.image_size):
        problems.append(f"it takes {tuple(image.shape[-2:])} images, this evaluation renders {env_cfg.image_size}")
    if problems:
        raise ValueError(f"baseline {path} does not match this evaluation: " + "; ".join(problems)
                         + ". Rebuild it with the `baseline_train` rule.")  # fmt: skip


def evaluate_baseline(policy_dir: str | Path, env_cfg: Any, cfg: Any, out_csv: str | Path,
                      out_frames_png: str | Path, progress: bool = True, *, env_factory: Any = None,
                      device: str = "cpu") -> list[dict[str, Any]]:  # fmt: skip
    """Evaluate one baseline checkpoint (``results/baselines/{baseline}/{task}/seed{seed}``) in every domain.

    Writes ``rollouts.csv`` in the poolings' format (``pvr`` = ``lerobot``, ``pooling`` = the baseline's name,
    ``random_init`` = 1 when its backbone was trained from scratch) and a frames strip.
    """
    from afa.baselines import BASELINE_PVR, baseline_label, load_baseline
    from afa.evaluation.evaluate import _check_failures, _write_frames_png

    policy_dir = Path(policy_dir)
    policy, pre, post, meta = load_baseline(policy_dir, device)
    _check(meta, policy, env_cfg, policy_dir)
    name, seed = meta.get("baseline", policy.config.type), int(meta.get("seed", 0))
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    actor = BaselineActor(policy, pre, post, seed, env_cfg.task)
    results = run_actor_rollouts(actor, f"{name}/{env_cfg.task}", env_cfg, cfg, seed, progress=progress,
                                 timings=timings, env_factory=env_factory)  # fmt: skip
    wall, n_steps = time.perf_counter() - t0, sum(r.steps for r in results)
    log.info("%s: %d rollouts, %d env-steps in %.1f s; seconds per component: %s", policy_dir, len(results),
             n_steps, wall, json.dumps({k: round(v, 2) for k, v in timings.items()}))  # fmt: skip
    _check_failures(results, cfg)
    random_init = int(bool(meta.get("random_init", True)))
    rows = [
        {"pvr": BASELINE_PVR, "pooling": name, "task": env_cfg.task, "seed": seed, "domain": r.domain,
         "rollout": r.rollout, "success": int(r.success), "steps": r.steps, "error": r.error,
         "scene": json.dumps(r.scene, sort_keys=True), "random_init": random_init}
        for r in results
    ]  # fmt: skip
    rollouts_file.write_rollouts(out_csv, rows)
    backbone = "backbone from scratch" if random_init else "ImageNet backbone"
    _write_frames_png(Path(out_frames_png), results, f"{baseline_label(name)} ({backbone}), {env_cfg.task}, "
                                                     f"seed {seed} (rollout 0 of each domain)")  # fmt: skip
    return rows
