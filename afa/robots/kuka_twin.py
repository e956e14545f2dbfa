"""A simulated KUKA LBR iiwa 14 pushing twin behind LeRobot's robot interface: ``KukaTwin`` (``--robot kuka``).

It is a ``lerobot.robots.Robot``, as ``afa.robots.twin.SO101Twin`` is: observation and action features are the
arm's seven joints named as its model names them (``lbr_iiwa_joint_1.pos`` ... ``lbr_iiwa_joint_7.pos``,
degrees) and the cameras ``top`` and ``front`` as (H, W, 3) uint8, so ``afa.robots.deploy``'s
``PolicyRunner`` and ``run_loop`` drive it unchanged. ``connect`` builds the scene of (domain, seed, episode)
(``afa.sim.kuka.layout``), ``send_action`` holds the seven targets for one control period (0.1 s of
simulated time), ``disconnect`` scores the episode (``result``: score 0 / 1, success, final block pose and its
errors, steps). Only the cameras in ``config.views`` are rendered.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.robots.config import RobotConfig
from lerobot.robots.robot import Robot

from afa.sim.kuka import CAMERAS, JOINTS, TARGET, KukaSim, sample_layout, yaw_error

__all__ = ["KukaTwinConfig", "KukaTwin", "make_kuka_twin"]


@RobotConfig.register_subclass("afa_kuka_twin")
@dataclass
class KukaTwinConfig(RobotConfig):
    domain: str = "id"
    seed: int = 0
    episode: int = 0
    height: int = 224
    width: int = 224
    views: tuple[str, ...] = CAMERAS  # the cameras rendered (LeRobot's ``cameras`` holds camera configs)
    calibration_dir: Path | None = field(default_factory=lambda: Path(tempfile.gettempdir()) / "afa_kuka_calibration")


class KukaTwin(Robot):
    """The pushing twin as a LeRobot robot (see the module docstring)."""

    config_class = KukaTwinConfig
    name = "afa_kuka_twin"

    def __init__(self, config: KukaTwinConfig):
        super().__init__(config)
        unknown = [c for c in config.views if c not in CAMERAS]
        if unknown:
            raise ValueError(f"the pushing twin has cameras {list(CAMERAS)}, not {unknown}")
        self.config = config
        self.sim: KukaSim | None = None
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
        self.sim = KukaSim(c.height, c.width)
        self.sim.reset(sample_layout(c.domain, c.seed, c.episode))
        self.result, self.frames = None, []

    def _need(self) -> KukaSim:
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
            raise ValueError(f"the action lacks {missing}; the pushing twin takes {list(self.action_features)}")
        targets = np.array([float(action[f"{j}.pos"]) for j in JOINTS])
        sim.step(targets)
        return {f"{j}.pos": float(v) for j, v in zip(JOINTS, targets)}

    def disconnect(self) -> None:
        sim = self._need()
        x, y, yaw = sim.block_pose
        self.result = {"score": sim.score(), "success": sim.success(), "x": x, "y": y, "yaw": yaw,
                       "pos_error": float(np.hypot(x - TARGET[0], y - TARGET[1])),
                       "yaw_error_deg": float(np.rad2deg(yaw_error(yaw))), "steps": sim.t}
        sim.close()
        self.sim = None


def make_kuka_twin(domain: str = "id", seed: int = 0, episode: int = 0, cameras: tuple[str, ...] = CAMERAS,
                   height: int = 224, width: int = 224) -> KukaTwin:
    """The pushing twin at the scene of (domain, seed, episode), through LeRobot's ``make_robot_from_config``."""
    from lerobot.robots import make_robot_from_config

    cfg = KukaTwinConfig(domain=domain, seed=seed, episode=episode, views=tuple(cameras), height=height,
                         width=width)
    try:
        return make_robot_from_config(cfg)
    except ValueError:  # LeRobot's factory knows its own robots only; the config's class is ours
        return KukaTwin(cfg)
