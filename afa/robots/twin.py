"""The simulated tabletop twins behind LeRobot's robot interface: one class, ``TwinRobot``, for every world of
``afa.sim.tabletop`` (as LeRobot's ``SOFollower`` serves so100 and so101), with one registered config per
world: ``SO101TwinConfig`` (``afa_so101_twin``, ``--robot twin`` of the deploy CLI) and ``KukaTwinConfig``
(``afa_kuka_twin``, ``--robot kuka``).

A twin is a ``lerobot.robots.Robot`` with its world's joints as observation and action features
(``{joint}.pos`` in the world's units: the SO-101 follower's with ``use_degrees=True``, the iiwa's degrees) and
its cameras as (H, W, 3) uint8, so ``afa.robots.deploy``'s ``PolicyRunner`` and ``run_loop``, the code that
drives a real arm, drive it unchanged. ``connect`` builds the scene of (domain, seed, rollout),
``send_action`` holds the targets for one control period (0.1 s of simulated time), ``disconnect`` scores the
episode (``result``: the simulator's ``result()``, such as score, lifted, placed, steps). Only the cameras in
``config.views`` are rendered (a policy that sees one camera need not pay for two).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.robots.config import RobotConfig
from lerobot.robots.robot import Robot

from afa.sim.tabletop import get_world

__all__ = ["TwinConfig", "SO101TwinConfig", "KukaTwinConfig", "TwinRobot", "SO101Twin", "KukaTwin", "make_robot",
           "make_twin", "make_kuka_twin"]


@dataclass
class TwinConfig(RobotConfig):
    """A twin's scene and cameras; ``world`` names the ``afa.sim.tabletop`` world."""

    world: str = ""
    domain: str = "id"
    seed: int = 0
    rollout: int = 0
    height: int = 224
    width: int = 224
    views: tuple[str, ...] | None = None  # the cameras rendered (None: all the world's)
    calibration_dir: Path | None = field(default_factory=lambda: Path(tempfile.gettempdir()) / "afa_twin_calibration")


@RobotConfig.register_subclass("afa_so101_twin")
@dataclass
class SO101TwinConfig(TwinConfig):
    world: str = "twin"


@RobotConfig.register_subclass("afa_kuka_twin")
@dataclass
class KukaTwinConfig(TwinConfig):
    world: str = "kuka"


class TwinRobot(Robot):
    """A tabletop world as a LeRobot robot (see the module docstring)."""

    config_class = TwinConfig
    name = "afa_twin"

    def __init__(self, config: TwinConfig):
        self.world = get_world(config.world)
        self.name = f"afa_{self.world.dataset}"
        super().__init__(config)
        views = self.world.cameras if config.views is None else tuple(config.views)
        unknown = [c for c in views if c not in self.world.cameras]
        if unknown:
            raise ValueError(f"the {self.world.title} twin has cameras {list(self.world.cameras)}, not {unknown}")
        self.config, self.views = config, views
        self.keys = [f"{j}.pos" for j in self.world.joints]
        self.sim: Any = None
        self.result: dict[str, Any] | None = None
        self.frames: list[np.ndarray] = []  # the first camera's frames when ``keep_frames`` is set
        self.keep_frames = False

    @property
    def observation_features(self) -> dict:
        cams = {c: (self.config.height, self.config.width, 3) for c in self.views}
        return {**{k: float for k in self.keys}, **cams}

    @property
    def action_features(self) -> dict:
        return {k: float for k in self.keys}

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
        self.sim = self.world.make_sim(c.height, c.width)
        self.sim.reset(self.world.sample_layout(c.domain, c.seed, c.rollout))
        self.result, self.frames = None, []

    def _need(self) -> Any:
        if self.sim is None:
            raise RuntimeError(f"{self} is not connected; call connect() first")
        return self.sim

    def get_observation(self) -> dict[str, Any]:
        sim = self._need()
        obs: dict[str, Any] = {k: float(v) for k, v in zip(self.keys, sim.joints)}
        for cam in self.views:
            obs[cam] = sim.render(cam)
        if self.keep_frames:
            first = self.world.cameras[0]
            self.frames.append(obs[first] if first in obs else sim.render(first))
        return obs

    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        sim = self._need()
        missing = [k for k in self.keys if k not in action]
        if missing:
            raise ValueError(f"the action lacks {missing}; the twin takes {list(self.action_features)}")
        targets = np.array([float(action[k]) for k in self.keys])
        sim.step(targets)
        return {k: float(v) for k, v in zip(self.keys, targets)}

    def disconnect(self) -> None:
        sim = self._need()
        self.result = sim.result()
        sim.close()
        self.sim = None


SO101Twin = KukaTwin = TwinRobot
_CONFIGS = {"twin": SO101TwinConfig, "kuka": KukaTwinConfig}


def make_robot(world: str, domain: str = "id", seed: int = 0, rollout: int = 0,
               cameras: tuple[str, ...] | None = None, height: int = 224, width: int = 224) -> TwinRobot:
    """The twin of ``world`` at the scene of (domain, seed, rollout), through LeRobot's ``make_robot_from_config``."""
    from lerobot.robots import make_robot_from_config

    cfg = _CONFIGS.get(world, TwinConfig)(world=world, domain=domain, seed=seed, rollout=rollout, height=height,
                                         width=width, views=None if cameras is None else tuple(cameras))
    try:
        return make_robot_from_config(cfg)
    except ValueError:  # LeRobot's factory knows its own robots only; the config's class is ours
        return TwinRobot(cfg)


def make_twin(domain: str = "id", seed: int = 0, rollout: int = 0, cameras: tuple[str, ...] | None = None,
              height: int = 224, width: int = 224) -> TwinRobot:
    """The SO-101 twin (``make_robot("twin", ...)``)."""
    return make_robot("twin", domain, seed, rollout, cameras, height, width)


def make_kuka_twin(domain: str = "id", seed: int = 0, rollout: int = 0, cameras: tuple[str, ...] | None = None,
                   height: int = 224, width: int = 224) -> TwinRobot:
    """The KUKA pushing twin (``make_robot("kuka", ...)``)."""
    return make_robot("kuka", domain, seed, rollout, cameras, height, width)
