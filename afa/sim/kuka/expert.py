"""The pushing twin's scripted expert: contact-aware pushes planned from the block's pose, joints by IK.

Each control step the expert reads the block's pose (x, y, yaw) and picks a *push*: a contact point on the
block's boundary and a direction into it, both in the block's frame (``plan``):

- while the yaw error exceeds ``ROT_START`` (then until it is below ``ROT_STOP``): a *turn*, pushing a long
  face near one end (``TURN_OFFSET`` of its half-length from the centre), the face chosen so that the
  push also moves the block towards the target;
- else while the centre is more than ``POS_STOP`` from the target: a *shove* on the face whose inward normal
  points most nearly at the target, at the face's centre shifted along it in proportion to the yaw error
  (``STEER``), so the push also holds the yaw;
- else done: the arm rises and holds.

A push is carried out in phases: ``over`` (the tip at ``Z_SAFE`` above the pre-contact point, ``CLEAR``
outside the face), ``down`` (to ``Z_PUSH``), ``push`` (the tip's goal is the contact point, recomputed from
the block's present pose, plus ``DEPTH`` into the block, so the pusher follows the face as the block turns),
and, when the plan changes, ``back`` (retreat from the face) and ``up``. The tip moves at most ``FAST`` per
step in free space and ``SLOW`` while pushing; ``afa.sim.kuka.ik.solve_ik`` turns each waypoint into seven
joint targets from the measured joints. The expert's only memory is its phase and its present push.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from afa.sim.kuka.layout import BLOCK_HALF, TARGET, yaw_error
from afa.sim.kuka.scene import TOOL_RADIUS

__all__ = ["Push", "plan", "Expert", "ROT_START", "ROT_STOP", "POS_STOP"]

ROT_START, ROT_STOP = np.deg2rad(6.0), np.deg2rad(2.5)
POS_STOP = 0.008
TURN_OFFSET = 0.8
STEER = 0.08  # m of contact shift per rad of yaw error while shoving
Z_SAFE, Z_PUSH = 0.08, 0.018
CLEAR = 0.025
DEPTH = 0.02
FAST, SLOW = 0.04, 0.012
TOL = 0.006
PATIENCE = 15  # steps a free move may take before its phase ends anyway (a goal at the edge of reach)


@dataclass(frozen=True)
class Push:
    """A push on face ``face`` at ``offset`` from the face's centre, in the block's frame; ``kind`` turn/shove."""

    kind: str
    face: int  # 0 +x, 1 -x, 2 +y, 3 -y (the face's outward normal in the block's frame)
    offset: float  # along the face, from its centre (m)


_FACES = (np.array([1.0, 0.0]), np.array([-1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.0, -1.0]))


def _rot(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def contact(push: Push, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """World (contact point on the face, inward unit direction) of ``push`` for a block at ``pose``."""
    out = _FACES[push.face]
    tangent = np.array([-out[1], out[0]])
    half = np.asarray(BLOCK_HALF[:2])
    p = out * half + tangent * push.offset
    R = _rot(pose[2])
    return np.asarray(pose[:2]) + R @ p, -(R @ out)


def plan(pose: tuple[float, float, float], pushing: Push | None = None) -> Push | None:
    """The push for a block at ``pose``; ``pushing``: the push under way, if the pusher is at the block.

    A turn under way runs until the yaw error is below ``ROT_STOP``; a shove under way keeps its face while
    the target lies more than ``POS_STOP`` / 2 ahead along it (else the face would flip at every step when
    the target lies diagonally, and each push would move the block a centimetre).
    """
    e = np.asarray(TARGET[:2]) - np.asarray(pose[:2])
    d_yaw = yaw_error(pose[2])
    R = _rot(pose[2])
    turning = pushing is not None and pushing.kind == "turn"
    if abs(d_yaw) > (ROT_STOP if turning else ROT_START):
        half_long = BLOCK_HALF[0]
        # a long face (+y or -y); its push moves the block along -out in the world: pick the one towards e
        face = max((2, 3), key=lambda f: float(-(R @ _FACES[f]) @ e))
        # contact r = out h + t l (t: out turned +90 degrees), force along -out: torque (r x F)_z = l
        return Push("turn", face, float(np.sign(d_yaw)) * TURN_OFFSET * half_long)
    ahead = None if pushing is None or pushing.kind != "shove" else float(-(R @ _FACES[pushing.face]) @ e)
    if ahead is not None and ahead > POS_STOP / 2:
        face = pushing.face
    elif np.linalg.norm(e) > POS_STOP:
        face = max(range(4), key=lambda f: float(-(R @ _FACES[f]) @ e))
    else:
        return None
    along = BLOCK_HALF[1] if face < 2 else BLOCK_HALF[0]
    return Push("shove", face, float(np.clip(STEER * d_yaw, -0.5 * along, 0.5 * along)))


class Expert:
    """Stateful scripted expert of one episode; ``act()`` returns the next seven joint targets (degrees)."""

    def __init__(self, sim: Any):
        import mujoco

        from afa.sim.kuka.env import HOME_DEG

        self.sim = sim
        self.scratch = mujoco.MjData(sim.model)
        self.rest = np.deg2rad(np.asarray(HOME_DEG))
        self.phase = "over"
        self.push: Push | None = None
        self.fixed = np.zeros(3)  # the goal of ``back`` and ``up``, set when they begin
        self.done = False
        self.n = 0  # steps in the present phase

    def _goal(self, pose: tuple[float, float, float], tip: np.ndarray) -> np.ndarray:
        if self.phase in ("back", "up"):
            return self.fixed
        if self.push is None:  # done: rise and hold
            return np.array([tip[0], tip[1], Z_SAFE])
        point, inward = contact(self.push, pose)
        pre = point - inward * (CLEAR + TOOL_RADIUS)
        if self.phase == "over":
            return np.array([*pre, Z_SAFE])
        if self.phase == "down":
            return np.array([*pre, Z_PUSH])
        e = np.asarray(TARGET[:2]) - np.asarray(pose[:2])
        depth = DEPTH if self.push.kind == "turn" else min(DEPTH, max(float(e @ inward), 0.0) + 0.005)
        return np.array([*(point - inward * TOOL_RADIUS + inward * depth), Z_PUSH])

    def _reached(self, goal: np.ndarray, tip: np.ndarray) -> bool:
        return bool(np.linalg.norm(goal - tip) < TOL or self.n >= PATIENCE)

    def _advance(self, pose: tuple[float, float, float], tip: np.ndarray) -> None:
        """The phase and push of this step, from the block's pose and the tip's position."""
        before = self.phase
        self._next_phase(pose, tip)
        self.n = self.n + 1 if self.phase == before else 0

    def _next_phase(self, pose: tuple[float, float, float], tip: np.ndarray) -> None:
        if self.phase in ("back", "up"):
            if not self._reached(self.fixed, tip):
                return
            self.phase = "over"
        new = plan(pose, self.push if self.phase == "push" else None)
        if self.phase in ("down", "push") and new != self.push:
            same_face = new is not None and new.kind == self.push.kind == "shove" and new.face == self.push.face
            if not same_face:
                _, inward = contact(self.push, pose)
                self.phase, self.fixed = "back", np.array([*(tip[:2] - inward * 0.025), Z_SAFE])
                return
        self.push = new
        if self.push is not None and self.phase in ("over", "down") and self._reached(self._goal(pose, tip), tip):
            self.phase = "down" if self.phase == "over" else "push"

    def act(self) -> np.ndarray:
        sim = self.sim
        pose, tip = sim.block_pose, sim.tip
        self._advance(pose, tip)
        self.done = self.push is None and self.phase == "over"
        goal = self._goal(pose, tip)
        step = SLOW if self.phase == "push" else FAST
        d = goal - tip
        nxt = tip + d * min(1.0, step / max(float(np.linalg.norm(d)), 1e-9))
        arm = _ik(sim, self.scratch, sim.data.qpos[sim.qadr].copy(), nxt, self.rest)
        return np.rad2deg(arm)


def _ik(sim: Any, scratch: Any, q: np.ndarray, target: np.ndarray, rest: np.ndarray) -> np.ndarray:
    from afa.sim.kuka.ik import solve_ik

    return solve_ik(sim.model, scratch, sim.qadr, sim.dadr, q, target, rest)
