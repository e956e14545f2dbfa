"""The pushing twin's simulation: joint-position control of the iiwa 14 in degrees, two cameras, scoring.

An action is the seven joint targets (degrees, ``JOINTS`` order), held by the position actuators for one
control period (``CONTROL_DT`` = 0.1 s, 50 physics steps of 2 ms): the twin runs at ``FPS`` = 10 frames per
second, as the SO-101 twin does. The simulator base (reset, step, cameras, masks, close) is
``afa.sim.tabletop.TabletopSim``. The observed state is the seven measured joint positions in degrees.

Success (the task's only score, 0 or 1): at the end of the episode the block's centre lies within
``POS_TOL`` of the target's and its yaw within ``YAW_TOL_DEG`` of the target's, modulo 180 degrees
(``on_target``, the rule the tests check on hand-set poses).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from afa.sim.kuka.assets import JOINTS
from afa.sim.kuka.layout import BLOCK_HALF, POS_TOL, TARGET, YAW_TOL_DEG, Layout, yaw_error
from afa.sim.tabletop import TabletopSim

__all__ = ["FPS", "CONTROL_DT", "HOME_DEG", "MASK_LABELS", "on_target", "block_pose_of", "KukaSim"]

FPS = 10
CONTROL_DT = 1.0 / FPS
#: Start pose (degrees): the pusher's tip 0.25 m above the table at x = 0.40 m, pointing straight down
#: (``afa.sim.kuka.expert.solve_ik`` from the zero pose, rounded to 0.1 degree).
HOME_DEG: tuple[float, ...] = (0.0, 14.6, 0.0, -117.9, 0.0, 47.5, 0.0)
#: Mask labels: {0 scene, 1 robot, 2 block, 3 target, 4 distractor}.
MASK_LABELS = {0: "scene", 1: "robot", 2: "block", 3: "target", 4: "distractor"}


def on_target(x: float, y: float, yaw: float, pos_tol: float = POS_TOL, yaw_tol_deg: float = YAW_TOL_DEG) -> bool:
    """Is a block at (x, y, yaw) inside the target region: centre within ``pos_tol`` (m), yaw within
    ``yaw_tol_deg`` modulo 180 degrees?"""
    d = float(np.hypot(x - TARGET[0], y - TARGET[1]))
    return bool(d <= pos_tol and abs(np.rad2deg(yaw_error(yaw))) <= yaw_tol_deg)


def block_pose_of(qpos7: np.ndarray) -> tuple[float, float, float]:
    """(x, y, yaw) of a freejoint's qpos (position, quaternion w x y z); yaw about +z."""
    w, qx, qy, qz = qpos7[3:7]
    return float(qpos7[0]), float(qpos7[1]), float(np.arctan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))


class KukaSim(TabletopSim):
    """One simulated pushing scene. ``reset(layout)``, then ``step(targets_deg)`` once per control period."""

    mask_groups = ("robot", "block", "target", "items")
    label = "pushing twin"

    def __init__(self, height: int = 224, width: int = 224):
        from afa.sim.kuka.scene import build_model, geom_groups

        model = build_model()
        super().__init__(model, JOINTS, geom_groups(model), height, width, FPS)
        m = self.model
        self.block_qadr = int(m.jnt_qposadr[m.joint("block").id])
        self.tip_site = int(m.site("tip").id)

    def home(self) -> np.ndarray:
        return np.asarray(HOME_DEG)

    def apply_layout(self, layout: Layout) -> None:
        from afa.sim.kuka.scene import apply_layout

        apply_layout(self.model, self.data, layout)

    @property
    def block_pose(self) -> tuple[float, float, float]:
        """The block's (x, y, yaw)."""
        return block_pose_of(self.data.qpos[self.block_qadr : self.block_qadr + 7])

    @property
    def tip(self) -> np.ndarray:
        """World position of the pusher's tip."""
        return self.data.site_xpos[self.tip_site].copy()

    def success(self) -> bool:
        """Is the block on the target now (and still on the table)?"""
        x, y, yaw = self.block_pose
        upright = abs(self.data.qpos[self.block_qadr + 2] - BLOCK_HALF[2]) < 0.01
        return upright and on_target(x, y, yaw)

    def score(self) -> float:
        return float(self.success())

    def result(self) -> dict[str, Any]:
        """Score 0 / 1, success, the block's final pose and its errors, steps."""
        x, y, yaw = self.block_pose
        return {"score": self.score(), "success": self.success(), "x": x, "y": y, "yaw": yaw,
                "pos_error": float(np.hypot(x - TARGET[0], y - TARGET[1])),
                "yaw_error_deg": float(np.rad2deg(yaw_error(yaw))), "steps": self.t}
