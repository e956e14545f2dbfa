"""Lockstep rollouts of one policy: a small scheduler of environment slots (used by :mod:`afa.evaluation.evaluate`).

``n_envs`` environments, one slot each. A slot holds one rollout (domain, index) at a time; every step the
scheduler batches the active slots' frames through ONE PVR forward and ONE policy forward, samples each
slot's action from that rollout's own generator, steps the slots, and refills a slot whose rollout ended
with the next pending rollout. Layouts are pure functions of (task, seed, rollout)
(``afa.sim.metaworld.eval_layout_index``: every pooling of a seed meets the same layouts, other seeds meet
others), scenes of (domain, task, seed, rollout), and each rollout's actions come from a generator seeded by
(seed, domain, rollout), so results do not depend on ``n_envs``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afa.core.utils import stable_hash

__all__ = ["RolloutResult", "SlotScheduler", "run_rollouts", "run_actor_rollouts", "action_generator", "frame_steps"]

log = logging.getLogger(__name__)


@dataclass
class RolloutResult:
    """The outcome of one rollout (``final_proprio`` is kept for determinism checks, not written)."""

    domain: str
    rollout: int
    success: bool = False
    steps: int = 0
    error: str = ""
    scene: dict[str, Any] = field(default_factory=dict)
    final_proprio: np.ndarray | None = None
    frames: list[tuple[int, np.ndarray]] = field(default_factory=list)


def action_generator(seed: int, domain: str, rollout: int):
    """CPU torch generator of the actions of one rollout: a function of (seed, domain, rollout) only."""
    import torch

    return torch.Generator().manual_seed(stable_hash("eval-actions", int(seed), domain, int(rollout)))


def frame_steps(max_steps: int, n: int = 5) -> set[int]:
    """Steps at which the frames strip keeps a frame: n evenly spaced from 0 to max_steps (plus the last)."""
    return {int(round(k * max_steps / (n - 1))) for k in range(n)}


@dataclass
class _Slot:
    env: Any
    result: RolloutResult | None = None
    rng: Any = None  # torch.Generator of this rollout
    image: np.ndarray | None = None
    proprio: np.ndarray | None = None


class SlotScheduler:
    """The rollouts of one policy over ``n_envs`` environment slots (see the module docstring)."""

    def __init__(self, envs: list[Any], jobs: list[tuple[str, int]], seed: int, task: str, max_steps: int,
                 keep_frames: bool, timings: dict[str, float], bar: Any = None) -> None:
        self.slots = [_Slot(env=e) for e in envs]
        self.pending = list(reversed(jobs))  # pop() from the end keeps the natural order
        self.results: dict[tuple[str, int], RolloutResult] = {}
        self.seed, self.task, self.max_steps = seed, task, max_steps
        self.keep_frames, self.frame_at = keep_frames, frame_steps(max_steps)
        self.t, self.bar = timings, bar

    def layout_index(self, i: int) -> int:
        """The ``"eval"`` episode index of rollout ``i``: a function of (seed, rollout), the same in every domain."""
        from afa.sim.metaworld import eval_layout_index

        return eval_layout_index(self.seed, i)

    def scene(self, domain: str, i: int) -> Any:
        from afa.sim.metaworld import sample_scene

        return sample_scene(domain, self.task, self.seed, i)

    def active(self) -> list[_Slot]:
        return [s for s in self.slots if s.result is not None]

    def finish(self, slot: _Slot) -> None:
        r = slot.result
        if slot.proprio is not None:
            r.final_proprio = slot.proprio.copy()
        self.results[(r.domain, r.rollout)] = r
        slot.result = slot.rng = None
        if self.bar is not None:
            self.bar.update(1)

    def start(self, slot: _Slot) -> None:
        """Give ``slot`` the next pending rollout that resets cleanly (failed resets are recorded)."""
        while self.pending:
            domain, i = self.pending.pop()
            scene = self.scene(domain, i)
            slot.result = RolloutResult(domain=domain, rollout=i, scene=scene.to_dict())
            slot.rng = action_generator(self.seed, domain, i)
            t0 = time.perf_counter()
            try:
                slot.env.apply_scene(scene)
                obs = slot.env.reset("eval", self.layout_index(i))
            except Exception as exc:  # noqa: BLE001 - a simulator fault is a failed rollout, not a crash
                slot.result.error = f"{type(exc).__name__}: {exc}"
                slot.image = slot.proprio = None
                self.finish(slot)
                continue
            finally:
                self.t["reset"] += time.perf_counter() - t0
            slot.image, slot.proprio = obs.image, obs.proprio
            if self.keep_frames and i == 0 and 0 in self.frame_at:
                slot.result.frames.append((0, obs.image.copy()))
            return

    def advance(self, slot: _Slot, action: np.ndarray) -> None:
        """Step one slot with its action; record the outcome and refill the slot when its rollout ends."""
        r = slot.result
        t0 = time.perf_counter()
        try:
            if not np.isfinite(action).all():  # MuJoCo would silently reset on a NaN control: make it loud
                raise FloatingPointError(f"non-finite action from the policy: {action.tolist()}")
            obs, success = slot.env.step(action)
        except Exception as exc:  # noqa: BLE001 - recorded; the job decides on the failed fraction
            self.t["env_step"] += time.perf_counter() - t0
            r.error, r.steps = f"{type(exc).__name__}: {exc}", r.steps + 1
            self.finish(slot)
            self.start(slot)
            return
        self.t["env_step"] += time.perf_counter() - t0
        r.steps += 1
        slot.image, slot.proprio = obs.image, obs.proprio
        done = bool(success) or r.steps >= self.max_steps
        if self.keep_frames and r.rollout == 0 and (r.steps in self.frame_at or done):
            r.frames.append((r.steps, obs.image.copy()))
        r.success = r.success or bool(success)
        if done:
            self.finish(slot)
            self.start(slot)


def _actions(policy: Any, pvr: Any, slots: list[_Slot], images: np.ndarray, proprio: np.ndarray, device: str,
             deterministic: bool, uses_tokens: bool, t: dict[str, float]) -> np.ndarray:
    """The PVR + policy forward over the active slots, then each slot's own action draw.

    On a GPU one batched forward for all slots. On the CPU one forward per slot: the CPU kernels' rounding
    depends on the batch size (a batch of 2 and one of 9 differ in the last bits of EfficientNet's features,
    enough to flip a borderline rollout), so per-slot forwards keep every rollout's numbers independent of
    ``n_envs`` and of which rollouts share a step, at the same cost per image (bench/bench_evaluate.py).
    """
    import torch

    from afa.policy import truncated_normal

    b = len(slots)
    for k, s in enumerate(slots):
        images[k], proprio[k] = s.image, s.proprio
    chunk = 1 if device == "cpu" else max(b, 1)
    t_pvr = t_policy = 0.0
    means = []
    for lo in range(0, b, chunk):
        t0 = time.perf_counter()
        out = pvr.encode(torch.from_numpy(images[lo : lo + chunk]).to(device))
        tokens = out.tokens.half().float() if uses_tokens else out.tokens  # as in the fp16 cache
        if device != "cpu":
            torch.cuda.synchronize()
        t1 = time.perf_counter()
        means.append(policy(tokens, out.global_feat.float(), torch.from_numpy(proprio[lo : lo + chunk]).to(device))
                     .float().cpu())  # fmt: skip
        t_pvr, t_policy = t_pvr + t1 - t0, t_policy + time.perf_counter() - t1
    mean = torch.cat(means)
    t2 = time.perf_counter()
    if deterministic:
        actions = mean.numpy()
    else:  # one generator per rollout: the draws do not depend on who shares the batch
        std = float(policy.action_std)
        actions = torch.cat([truncated_normal(mean[k : k + 1], std, generator=s.rng) for k, s in enumerate(slots)]).numpy()
    t["pvr"] += t_pvr
    t["policy"] += t_policy
    t["sample"] += time.perf_counter() - t2
    return actions


def run_rollouts(policy: Any, pvr: Any, env_cfg: Any, cfg: Any, seed: int, device: str = "cpu", progress: bool = True,
                 timings: dict[str, float] | None = None, keep_frames: bool = True,
                 env_factory: Callable[[Any], Any] | None = None) -> list[RolloutResult]:
    """Run every (domain, rollout) of ``cfg`` (an ``EvalConfig``) with ``cfg.n_envs`` environments in lockstep.

    Args:
        policy: an ``afa.policy.model.Policy`` in eval mode on ``device``; pvr: an ``afa.pvr.PVR`` on ``device``.
        env_cfg: ``afa.sim.metaworld.EnvConfig`` of the task. seed: the policy's training seed (seeds the actions).
        timings: if given, seconds per component are added to it: ``make_envs`` (building the lockstep
            environments), ``reset`` (layout, scene, first render), ``env_step`` (physics + render), ``pvr``,
            ``policy``, ``sample``.
        keep_frames: keep a few frames of rollout 0 of each domain (for the report's strip).
        env_factory: builds one environment from ``env_cfg`` (default ``afa.sim.metaworld.VisuomotorEnv``; tests pass a
            subclass that injects simulator faults).

    Returns:
        One ``RolloutResult`` per rollout, ordered by (domain as in ``cfg.domains``, rollout).
    """
    import torch

    uses_tokens = getattr(getattr(policy, "pooling", None), "uses_tokens", True)
    n_envs, size = min(cfg.n_envs, len(cfg.domains) * cfg.n_rollouts), env_cfg.image_size
    images = np.empty((max(n_envs, 1), size, size, 3), dtype=np.uint8)  # reused every step
    proprio = np.empty((max(n_envs, 1), 4), dtype=np.float32)

    def actor(active: list[_Slot], t: dict[str, float]) -> np.ndarray:
        return _actions(policy, pvr, active, images, proprio, device, cfg.deterministic, uses_tokens, t)

    with torch.inference_mode():
        return run_actor_rollouts(actor, f"{pvr.name}/{env_cfg.task}", env_cfg, cfg, seed, progress=progress,
                                  timings=timings, keep_frames=keep_frames, env_factory=env_factory)  # fmt: skip


def run_actor_rollouts(actor: Callable[[list[_Slot], dict[str, float]], np.ndarray], name: str, env_cfg: Any,
                       cfg: Any, seed: int, progress: bool = True, timings: dict[str, float] | None = None,
                       keep_frames: bool = True, env_factory: Callable[[Any], Any] | None = None) -> list[RolloutResult]:
    """The lockstep loop of :func:`run_rollouts` for any policy: ``actor(active_slots, timings)`` gives their actions.

    Each slot exposes ``image`` (H, W, 3 uint8), ``proprio`` (4,) and ``result`` (its rollout's ``domain`` and
    ``rollout``), so an actor with per-rollout state (an action queue) keys it on ``(domain, rollout)``.
    Scenes, layouts and scheduling are those of :class:`SlotScheduler`, the same for every policy.
    """
    from afa.sim.metaworld import VisuomotorEnv

    t = timings if timings is not None else {}
    for k in ("make_envs", "reset", "env_step", "pvr", "policy", "sample"):
        t.setdefault(k, 0.0)
    jobs = [(d, i) for d in cfg.domains for i in range(cfg.n_rollouts)]
    n_envs = min(cfg.n_envs, len(jobs))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), desc=f"eval {name} seed{seed}", unit="rollout", leave=False)
    envs: list[Any] = []
    try:
        t0 = time.perf_counter()
        for _ in range(n_envs):
            envs.append((env_factory or VisuomotorEnv)(env_cfg))
        t["make_envs"] += time.perf_counter() - t0
        sched = SlotScheduler(envs, jobs, seed, env_cfg.task, cfg.max_steps, keep_frames, t, bar)
        for s in sched.slots:
            sched.start(s)
        while active := sched.active():
            actions = actor(active, t)
            for k, s in enumerate(active):
                sched.advance(s, actions[k])
    finally:
        for e in envs:
            try:
                e.close()
            except Exception:  # noqa: BLE001 - closing must not hide the real error
                log.exception("closing an environment failed")
        if bar is not None:
            bar.close()
    return [sched.results[j] for j in jobs]
