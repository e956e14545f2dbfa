"""The twin's simulation: joint-position control in the SO-101 follower's units, two cameras, scoring.

Units are those of LeRobot's ``so101_follower`` with ``use_degrees=True`` (its default): the five arm joints
in degrees (the model's zero is the middle of each joint's range, as a calibrated follower's is), the
gripper in 0-100 over its range (0 closed, 100 open). An action is the six joint targets, held by the
model's position actuators for one control period (``CONTROL_DT`` = 0.1 s, 50 physics steps of 2 ms):
the twin runs at ``FPS`` = 10 frames per second.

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

__all__ = ["FPS", "CONTROL_DT", "LIFT_HEIGHT", "HOME_DEG", "TwinSim", "score_of", "to_lerobot", "from_lerobot",
           "MASK_LABELS"]

FPS = 10
CONTROL_DT = 1.0 / FPS
LIFT_HEIGHT = 0.03
#: Start pose (LeRobot units): the arm drawn in towards its base, the grasp point 13 cm out and 9 cm above the
#: table, pointing down, jaws open. From it the top camera sees the whole box in every layout (209-232 of its
#: pixels over 20 layouts; the earlier start, panned 8 degrees with the grasp point 17 cm out, covered up to
#: three quarters of it: 58 pixels in the worst layout). ``twin_diagnostics`` measures what this changes.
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


class TwinSim:
    """One simulated SO-101 scene. ``reset(layout)``, then ``step(targets)`` once per control period."""

    def __init__(self, height: int = 224, width: int = 224, decimated: bool = True):
        import mujoco

        from afa.sim.so101.scene import build_model, geom_groups

        self.model = build_model(decimated)
        self.data = mujoco.MjData(self.model)
        self.height, self.width = int(height), int(width)
        self._renderer: Any = None
        self.n_substeps = int(round(CONTROL_DT / self.model.opt.timestep))
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in JOINTS])
        self.dadr = np.array([m.jnt_dofadr[m.joint(j).id] for j in JOINTS])
        self.act_ids = np.array([m.actuator(j).id for j in JOINTS])
        self.ctrl_lo, self.ctrl_hi = m.actuator_ctrlrange[self.act_ids].T
        self.box_qadr = int(m.jnt_qposadr[m.joint("box").id])
        self.groups = geom_groups(m)
        self.pad_ids = {m.geom("fixed_jaw_pad").id, m.geom("moving_jaw_pad").id}
        self.box_geom = int(m.geom("box").id)
        self.layout: Layout | None = None
        self.lifted = False
        self.t = 0

    # -- state ---------------------------------------------------------------------------------------
    def reset(self, layout: Layout) -> None:
        import mujoco

        from afa.sim.so101.scene import apply_layout

        apply_layout(self.model, self.data, layout)
        home = from_lerobot(self.model, np.asarray(HOME_DEG))
        self.data.qpos[self.qadr] = home
        self.data.ctrl[self.act_ids] = home
        mujoco.mj_forward(self.model, self.data)
        self.layout, self.lifted, self.t = layout, False, 0

    @property
    def joints(self) -> np.ndarray:
        """Measured joint positions in follower units (JOINTS order)."""
        return to_lerobot(self.model, self.data.qpos[self.qadr])

    @property
    def box_pos(self) -> np.ndarray:
        return self.data.qpos[self.box_qadr : self.box_qadr + 3].copy()

    def step(self, targets: np.ndarray) -> None:
        """Hold the six joint targets (follower units) for one control period."""
        import mujoco

        targets = np.asarray(targets, np.float64)
        if targets.shape != (6,) or not np.isfinite(targets).all():
            raise ValueError(f"the twin takes 6 finite joint targets ({', '.join(JOINTS)}), got {targets}")
        ctrl = np.clip(from_lerobot(self.model, targets), self.ctrl_lo, self.ctrl_hi)
        self.data.ctrl[self.act_ids] = ctrl
        for _ in range(self.n_substeps):
            mujoco.mj_step(self.model, self.data)
        self.t += 1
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

    # -- cameras -------------------------------------------------------------------------------------
    def _r(self) -> Any:
        if self._renderer is None:
            import mujoco

            from afa.sim.gl import check_display

            check_display()
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        return self._renderer

    def render(self, camera: str) -> np.ndarray:
        """RGB uint8 (H, W, 3) of ``camera`` (``top`` or ``wrist``)."""
        r = self._r()
        r.update_scene(self.data, camera=camera)
        return r.render().copy()

    def masks(self, camera: str = "top") -> np.ndarray:
        """Per-pixel labels uint8 (H, W) of ``camera`` (``MASK_LABELS``)."""
        r = self._r()
        r.enable_segmentation_rendering()
        try:
            r.update_scene(self.data, camera=camera)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        import mujoco

        ids, types = seg[..., 0], seg[..., 1]
        out = np.zeros(ids.shape, np.uint8)
        geom = types == int(mujoco.mjtObj.mjOBJ_GEOM)
        for label, key in ((1, "robot"), (2, "box"), (3, "can"), (4, "items")):
            out[geom & np.isin(ids, self.groups[key])] = label
        return out

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


