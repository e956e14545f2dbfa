"""A simulated SO-101 follower behind LeRobot's robot interface: ``SO101Twin`` (``--robot twin`` of the deploy CLI).

It is a ``lerobot.robots.Robot`` with the follower's observation and action features (``shoulder_pan.pos``
... ``gripper.pos`` in the follower's units, ``use_degrees=True``; cameras ``top`` and ``wrist`` as
(H, W, 3) uint8), so ``afa.robots.deploy``'s ``PolicyRunner`` and ``run_loop``, the code that drives the
real arm, drive it unchanged. ``connect`` builds the scene of (domain, seed, rollout)
(``afa.sim.so101.layout``), ``send_action`` holds the six targets for one control period (0.1 s of
simulated time), ``disconnect`` scores the episode (``result``: score 0 / 0.5 / 1, lifted, placed, steps).
Only the cameras in ``config.views`` are rendered (a policy that sees one camera need not pay for two).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.robots.config import RobotConfig
from lerobot.robots.robot import Robot

from afa.sim.so101 import CAMERAS, JOINTS, TwinSim, sample_layout

__all__ = ["SO101TwinConfig", "SO101Twin", "make_twin"]


@RobotConfig.register_subclass("afa_so101_twin")
@dataclass
class SO101TwinConfig(RobotConfig):
    domain: str = "id"
    seed: int = 0
    rollout: int = 0
    height: int = 224
    width: int = 224
    views: tuple[str, ...] = CAMERAS  # the cameras rendered (LeRobot's ``cameras`` holds camera configs)
    calibration_dir: Path | None = field(default_factory=lambda: Path(tempfile.gettempdir()) / "afa_twin_calibration")


class SO101Twin(Robot):
    """The twin as a LeRobot robot (see the module docstring)."""

    config_class = SO101TwinConfig
    name = "afa_so101_twin"

    def __init__(self, config: SO101TwinConfig):
        super().__init__(config)
        unknown = [c for c in config.views if c not in CAMERAS]
        if unknown:
            raise ValueError(f"the twin has cameras {list(CAMERAS)}, not {unknown}")
        self.config = config
        self.sim: TwinSim | None = None
        self.result: dict[str, Any] | None = None
        self.frames: list[np.ndarray] = []  # the top camera's frames when ``keep_frames`` is set
        self.keep_frames = False

    @property
    def observation_features(self) -> dict:
        cams = {c: (self.config.height, self.config.width, 3) for c in self.config.views}
        return {**{f"{j}.pos": float for j in JOINTS}, **cams}

    @property
    def action_features(self) -> dict:
        return {f"{j}.pos": float for j in JOINTS}

    @property
    def is_connected(self) -> bool:
        return self.sim is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate: the twin's joint zeros are its model's."""

    def configure(self) -> None:
        """Nothing to configure."""

    def connect(self, calibrate: bool = True) -> None:
        if self.sim is not None:
            raise RuntimeError(f"{self} is already connected")
        c = self.config
        self.sim = TwinSim(c.height, c.width)
        self.sim.reset(sample_layout(c.domain, c.seed, c.rollout))
        self.result, self.frames = None, []

    def _need(self) -> TwinSim:
        if self.sim is None:
            raise RuntimeError(f"{self} is not connected; call connect() first")
        return self.sim

    def get_observation(self) -> dict[str, Any]:
        sim = self._need()
        obs: dict[str, Any] = {f"{j}.pos": float(v) for j, v in zip(JOINTS, sim.joints)}
        for cam in self.config.views:
            obs[cam] = sim.render(cam)
        if self.keep_frames:
            self.frames.append(obs["top"] if "top" in obs else sim.render("top"))
        return obs

    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        sim = self._need()
        missing = [f"{j}.pos" for j in JOINTS if f"{j}.pos" not in action]
        if missing:
            raise ValueError(f"the action lacks {missing}; the twin takes {list(self.action_features)}")
        targets = np.array([float(action[f"{j}.pos"]) for j in JOINTS])
        sim.step(targets)
        return {f"{j}.pos": float(v) for j, v in zip(JOINTS, targets)}

    def disconnect(self) -> None:
        sim = self._need()
        self.result = {"score": sim.score(), "lifted": bool(sim.lifted), "placed": sim.placed(), "steps": sim.t}
        sim.close()
        self.sim = None


def make_twin(domain: str = "id", seed: int = 0, rollout: int = 0, cameras: tuple[str, ...] = CAMERAS,
              height: int = 224, width: int = 224) -> SO101Twin:
    """The twin at the scene of (domain, seed, rollout), through LeRobot's ``make_robot_from_config``."""
    from lerobot.robots import make_robot_from_config

    cfg = SO101TwinConfig(domain=domain, seed=seed, rollout=rollout, views=tuple(cameras), height=height,
                          width=width)
    try:
        return make_robot_from_config(cfg)
    except ValueError:  # LeRobot's factory knows its own robots only; the config's class is ours
        return SO101Twin(cfg)


