"""The twin's simulation: joint-position control in the SO-101 follower's units, two cameras, scoring.

Units are those of LeRobot's ``so101_follower`` with ``use_degrees=True`` (its default): the five arm joints
in degrees (the model's zero is the middle of each joint's range, as a calibrated follower's is), the
gripper in 0-100 over its range (0 closed, 100 open). An action is the six joint targets, held by the
model's position actuators for one control period (``CONTROL_DT`` = 0.1 s, 50 physics steps of 2 ms):
the twin runs at ``FPS`` = 10 frames per second. The simulator base (reset, step, cameras, masks, close) is
``afa.sim.tabletop.TabletopSim``; here are the units, the start pose, the layout and the score.

Scoring (the paper's: 0.5 for the pick, 0.5 for the place), read from the simulator state:
``lifted`` once the box's centre has risen ``LIFT_HEIGHT`` above its start; ``placed`` when the box's
centre lies within ``CAN_INNER_RADIUS - BOX_HALF / 2`` of the can's axis, below the rim, and neither
fingertip pad touches it (it rests, released). Score: 1 if
placed at the end, 0.5 if lifted at any time, else 0. A box pushed along the table never rises: 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from afa.sim.so101.assets import JOINTS
from afa.sim.so101.layout import BOX_HALF, CAN_HEIGHT, CAN_INNER_RADIUS, CAN_XY, Layout
from afa.sim.tabletop import TabletopSim

__all__ = ["FPS", "CONTROL_DT", "LIFT_HEIGHT", "HOME_DEG", "TwinSim", "score_of", "to_lerobot", "from_lerobot",
           "MASK_LABELS"]

FPS = 10
CONTROL_DT = 1.0 / FPS
LIFT_HEIGHT = 0.03
#: Start pose (LeRobot units): the arm drawn in towards its base, the grasp point 13 cm out and 9 cm above the
#: table, pointing down, jaws open. The top camera (at the arm's right, looking ~45 degrees down) sees the box
#: at this pose in every layout: 260-669 of its 224 x 224 pixels over the 20 in-domain layouts of seed 0
#: (``(masks("top") == 2).sum()`` after ``reset``, measured at 8a4ea56). ``twin_diagnostics`` measures what
#: the pose changes.
HOME_DEG: tuple[float, ...] = (0.0, -60.0, 45.0, 95.0, 100.0, 60.0)
#: Mask labels, as the demos' (``afa.io.demos.MASK_LABELS``) with the task's objects split:
#: ``masks`` uses {0 scene, 1 robot, 2 object (box and can)}; ``masks_fine`` {.., 2 box, 3 can, 4 distractor}.
MASK_LABELS = {0: "scene", 1: "robot", 2: "box", 3: "can", 4: "distractor"}


def _gripper_range(model: Any) -> tuple[float, float]:
    lo, hi = model.actuator("gripper").ctrlrange
    return float(lo), float(hi)


def to_lerobot(model: Any, q: np.ndarray) -> np.ndarray:
    """Joint angles (rad, JOINTS order) -> follower units (deg x5, gripper 0-100)."""
    q = np.asarray(q, np.float64)
    lo, hi = _gripper_range(model)
    return np.concatenate([np.rad2deg(q[:5]), [100.0 * (q[5] - lo) / (hi - lo)]])


def from_lerobot(model: Any, v: np.ndarray) -> np.ndarray:
    """Follower units -> joint angles (rad)."""
    v = np.asarray(v, np.float64)
    lo, hi = _gripper_range(model)
    return np.concatenate([np.deg2rad(v[:5]), [lo + (hi - lo) * v[5] / 100.0]])


def score_of(lifted: bool, placed: bool) -> float:
    """The paper's score: 1 in the can, 0.5 picked (lifted) but not placed, 0 otherwise."""
    return 1.0 if placed else 0.5 if lifted else 0.0


class TwinSim(TabletopSim):
    """One simulated SO-101 scene. ``reset(layout)``, then ``step(targets)`` once per control period."""

    mask_groups = ("robot", "box", "can", "items")

    def __init__(self, height: int = 224, width: int = 224, decimated: bool = True):
        from afa.sim.so101.scene import build_model, geom_groups

        model = build_model(decimated)
        super().__init__(model, JOINTS, geom_groups(model), height, width, FPS)
        m = self.model
        self.box_qadr = int(m.jnt_qposadr[m.joint("box").id])
        self.pad_ids = {m.geom("fixed_jaw_pad").id, m.geom("moving_jaw_pad").id}
        self.box_geom = int(m.geom("box").id)
        self.lifted = False

    def to_rad(self, v: np.ndarray) -> np.ndarray:
        return from_lerobot(self.model, v)

    def to_units(self, q: np.ndarray) -> np.ndarray:
        return to_lerobot(self.model, q)

    def home(self) -> np.ndarray:
        return np.asarray(HOME_DEG)

    def apply_layout(self, layout: Layout) -> None:
        from afa.sim.so101.scene import apply_layout

        apply_layout(self.model, self.data, layout)

    def reset(self, layout: Layout) -> None:
        super().reset(layout)
        self.lifted = False

    @property
    def box_pos(self) -> np.ndarray:
        return self.data.qpos[self.box_qadr : self.box_qadr + 3].copy()

    def after_step(self) -> None:
        if self.box_pos[2] > BOX_HALF + LIFT_HEIGHT:
            self.lifted = True

    def box_held(self) -> bool:
        """Is either fingertip pad touching the box?"""
        d = self.data
        for c in d.contact[: d.ncon]:
            pair = {int(c.geom1), int(c.geom2)}
            if self.box_geom in pair and pair & self.pad_ids:
                return True
        return False

    def placed(self) -> bool:
        p = self.box_pos
        inside = np.linalg.norm(p[:2] - np.asarray(CAN_XY)) < CAN_INNER_RADIUS - BOX_HALF * 0.5
        return bool(inside and p[2] < CAN_HEIGHT and not self.box_held())

    def score(self) -> float:
        return score_of(self.lifted, self.placed())

    def result(self) -> dict[str, Any]:
        """Score 0 / 0.5 / 1, lifted, placed, steps."""
        return {"score": self.score(), "lifted": bool(self.lifted), "placed": self.placed(), "steps": self.t}
