"""The SO-101 twin's policies that see the simulator's state, not images: the ladder's privileged and
proprioception-only rungs (``afa.robots.twin_diagnostics``).

``replay_expert`` re-runs the scripted expert on layouts without rendering (as the recorder ran it);
``train_state_policy`` trains the twin's learner on the replay given the box's true pose or nothing but the
joints; ``rollout_state_policy`` runs such a policy in closed loop, again without rendering.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

__all__ = ["Replay", "box_pose", "replay_expert", "privileged_input", "train_state_policy", "rollout_state_policy"]


@dataclass
class Replay:
    """The expert re-run on layouts without rendering: per frame (N), as the recording saw it before each action."""

    state: np.ndarray  # (N, 6) joints, follower units
    action: np.ndarray  # (N, 6) the expert's targets
    box: np.ndarray  # (N, 4) box x, y, z (m) and yaw (rad)
    step: np.ndarray  # (N,)
    episode: np.ndarray  # (N,)
    phase: np.ndarray  # (N,) the expert's phase name at the action
    scores: list[float]


def box_pose(sim: Any) -> np.ndarray:
    q = sim.data.qpos[sim.box_qadr : sim.box_qadr + 7]
    w, x, y, z = q[3:7]
    return np.array([q[0], q[1], q[2], math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))])


def replay_expert(layouts: Sequence[Any], max_steps: int, sim: Any = None) -> Replay:
    """Run the scripted expert on each layout through the recorder's own loop (``afa.sim.tabletop.run_expert``,
    no noise), keeping per frame what its ``on_step`` hook sees: the state, the box and the expert's phase."""
    from afa.sim.so101 import WORLD, TwinSim
    from afa.sim.tabletop import run_expert

    sim = sim or TwinSim()
    rows: dict[str, list] = {k: [] for k in ("state", "action", "box", "step", "episode", "phase")}
    scores = []
    for e, layout in enumerate(layouts):

        def keep(s: Any, action: np.ndarray, expert: Any, e: int = e) -> None:
            for k, v in (("state", s.joints.copy()), ("action", action), ("box", box_pose(s)), ("step", s.t),
                         ("episode", e), ("phase", expert.phase.value)):  # fmt: skip
                rows[k].append(v)

        score, _ = run_expert(WORLD, sim, layout, max_steps, keep)
        scores.append(score)
    return Replay(np.asarray(rows["state"]), np.asarray(rows["action"]), np.asarray(rows["box"]),
                  np.asarray(rows["step"]), np.asarray(rows["episode"]), np.asarray(rows["phase"]), scores)


def privileged_input(box: np.ndarray) -> np.ndarray:
    """The privileged policy's 'image feature': box x, y, z (m) and its yaw as sin / cos of 4 x yaw (a cube
    repeats every 90 degrees), (N, 5)."""
    box = np.asarray(box, np.float64).reshape(-1, 4)
    return np.column_stack([box[:, :3], np.sin(4 * box[:, 3]), np.cos(4 * box[:, 3])]).astype(np.float32)


def train_state_policy(rep: Replay, kind: str, cfg: Any, seed: int = 0) -> Any:
    """The twin's learner (``global`` pooling + MLP, min-max actions) on the replay, given the box pose
    (``kind="privileged"``) or zeros in its place (``"proprio"``: the joints only).

    The pose is z-scored with the training frames' statistics (``feature_norm``), as the joints always are:
    unscaled, 5 mm of box position is 0.005 of an input the MLP must resolve (docs/twin-run/ladder: 15 of 40
    held-out layouts placed unscaled, 33 of 40 z-scored, at 10,000 steps)."""
    import dataclasses

    from afa.policy.learner import TrainData, fit

    if kind not in ("privileged", "proprio"):
        raise ValueError(f"unknown state policy {kind!r}; allowed: privileged, proprio")
    g = privileged_input(rep.box)
    if kind == "proprio":
        g = np.zeros_like(g)
    data = TrainData(global_feat=torch.from_numpy(g), tokens=None,
                     proprio=torch.from_numpy(rep.state.astype(np.float32)),
                     actions=torch.from_numpy(rep.action.astype(np.float32)), episode=rep.episode)
    cfg = dataclasses.replace(cfg, feature_norm=True)
    return fit(data, "global", [seed], cfg, action_norm="minmax", progress=False)[0]


def rollout_state_policy(policy: Any, kind: str, layouts: Sequence[Any], max_steps: int, sim: Any = None,
                         low: np.ndarray | None = None, high: np.ndarray | None = None) -> list[dict[str, Any]]:
    """Closed-loop rollouts of a state policy on ``layouts`` without rendering: score, lifted, placed per rollout.

    ``low``/``high``: the per-joint limits the deploy path clamps to (the training actions' range)."""
    from afa.sim.so101 import TwinSim

    sim = sim or TwinSim()
    out = []
    for layout in layouts:
        sim.reset(layout)
        for _ in range(max_steps):
            g = privileged_input(box_pose(sim))
            if kind == "proprio":
                g = np.zeros_like(g)
            a = policy.act(None, torch.from_numpy(g), torch.tensor(sim.joints[None], dtype=torch.float32),
                           deterministic=True)[0].numpy().astype(np.float64)  # fmt: skip
            if low is not None:
                a = np.clip(a, low, high)
            sim.step(a)
        out.append({"score": sim.score(), "lifted": bool(sim.lifted), "placed": sim.placed()})
    return out
