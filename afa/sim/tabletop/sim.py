"""The simulator base of every tabletop world: joint-position control, cameras, masks, cleanup.

A world subclasses ``TabletopSim`` with its model and what is its own: the joints' units (``to_rad`` /
``to_units``), the start pose (``home``), how a layout enters the model (``apply_layout``), what a step
records (``after_step``), its score and its result. Everything else is here, once:

- ``reset(layout)``: the layout applied, the arm at home (positions and actuator targets), ``t = 0``;
- ``step(targets)``: the targets (the world's units) clipped to the actuators' range and held for one control
  period of ``n_substeps`` physics steps (``1 / fps`` seconds);
- ``render(camera)``: RGB uint8 (H, W, 3); ``masks(camera)``: per-pixel labels uint8 (H, W), label ``k + 1``
  for the geoms of ``mask_groups[k]`` (0 for the rest);
- ``close()`` (or ``with``): the renderer released.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["TabletopSim"]


class TabletopSim:
    """One simulated tabletop scene. ``reset(layout)``, then ``step(targets)`` once per control period.

    Args:
        model: the compiled MuJoCo model (its actuators named as ``joints``).
        joints: the controlled joints, in the action's order.
        groups: geom ids per mask group name (``mask_groups`` names those labelled 1, 2, ...).
        fps: control periods per second.
    """

    #: The names of the mask labels 1, 2, ... (keys of ``groups``); 0 is the scene.
    mask_groups: tuple[str, ...] = ("robot",)
    #: How the error of a bad action names the robot.
    label = "twin"

    def __init__(self, model: Any, joints: tuple[str, ...], groups: dict[str, np.ndarray], height: int = 224,
                 width: int = 224, fps: int = 10):
        import mujoco

        self.model = model
        self.data = mujoco.MjData(model)
        self.joint_names = tuple(joints)
        self.height, self.width = int(height), int(width)
        self._renderer: Any = None
        self.n_substeps = int(round(1.0 / fps / model.opt.timestep))
        m = model
        self.qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in joints])
        self.dadr = np.array([m.jnt_dofadr[m.joint(j).id] for j in joints])
        self.act_ids = np.array([m.actuator(j).id for j in joints])
        self.ctrl_lo, self.ctrl_hi = m.actuator_ctrlrange[self.act_ids].T
        self.groups = groups
        self.layout: Any = None
        self.t = 0

    # -- the world's own ------------------------------------------------------------------------------
    def to_rad(self, v: np.ndarray) -> np.ndarray:
        """The world's joint units -> joint angles (rad)."""
        return np.deg2rad(np.asarray(v, np.float64))

    def to_units(self, q: np.ndarray) -> np.ndarray:
        """Joint angles (rad) -> the world's joint units."""
        return np.rad2deg(np.asarray(q, np.float64))

    def home(self) -> np.ndarray:
        """The start pose, in the world's units."""
        raise NotImplementedError

    def apply_layout(self, layout: Any) -> None:
        """Put ``layout`` into the model and data (``mj_resetData`` first)."""
        raise NotImplementedError

    def after_step(self) -> None:
        """What a world records after each control period (a lift, say)."""

    def score(self) -> float:
        raise NotImplementedError

    def result(self) -> dict[str, Any]:
        """The episode's outcome: ``score``, ``steps`` and the world's own measures."""
        return {"score": self.score(), "steps": self.t}

    # -- shared ----------------------------------------------------------------------------------------
    def reset(self, layout: Any) -> None:
        import mujoco

        self.apply_layout(layout)
        home = self.to_rad(np.asarray(self.home()))
        self.data.qpos[self.qadr] = home
        self.data.ctrl[self.act_ids] = home
        mujoco.mj_forward(self.model, self.data)
        self.layout, self.t = layout, 0

    @property
    def joints(self) -> np.ndarray:
        """Measured joint positions in the world's units (``joint_names`` order)."""
        return self.to_units(self.data.qpos[self.qadr])

    def step(self, targets: np.ndarray) -> None:
        """Hold the joint targets (the world's units) for one control period."""
        import mujoco

        targets = np.asarray(targets, np.float64)
        n = len(self.joint_names)
        if targets.shape != (n,) or not np.isfinite(targets).all():
            raise ValueError(f"the {self.label} takes {n} finite joint targets ({', '.join(self.joint_names)}), "
                             f"got {targets}")
        self.data.ctrl[self.act_ids] = np.clip(self.to_rad(targets), self.ctrl_lo, self.ctrl_hi)
        for _ in range(self.n_substeps):
            mujoco.mj_step(self.model, self.data)
        self.t += 1
        self.after_step()

    def _r(self) -> Any:
        if self._renderer is None:
            import mujoco

            from afa.sim.gl import check_display

            check_display()
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        return self._renderer

    def render(self, camera: str) -> np.ndarray:
        """RGB uint8 (H, W, 3) of ``camera``."""
        r = self._r()
        r.update_scene(self.data, camera=camera)
        return r.render().copy()

    def masks(self, camera: str = "top") -> np.ndarray:
        """Per-pixel labels uint8 (H, W) of ``camera``: ``k + 1`` for the geoms of ``mask_groups[k]``."""
        import mujoco

        r = self._r()
        r.enable_segmentation_rendering()
        try:
            r.update_scene(self.data, camera=camera)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        ids, types = seg[..., 0], seg[..., 1]
        out = np.zeros(ids.shape, np.uint8)
        geom = types == int(mujoco.mjtObj.mjOBJ_GEOM)
        for label, key in enumerate(self.mask_groups, start=1):
            out[geom & np.isin(ids, self.groups[key])] = label
        return out

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> TabletopSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
