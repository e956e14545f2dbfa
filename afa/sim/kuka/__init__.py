"""A simulated KUKA LBR iiwa 14 pushing a block onto a target: the paper's second real-world task (Table II).

``assets`` (the arm's URDF from PyPI ``pybullet`` 3.2.7, committed in ``resources/kuka_iiwa``), ``layout``
(scenes as pure functions of (domain, seed, episode); success tolerances), ``scene`` (the MuJoCo model: arm,
pusher, block, target, cameras, the SO-101 twin's items), ``env`` (joint control in degrees, cameras, masks,
scoring), ``ik`` (damped least squares on ``mj_jacSite``), ``expert`` (contact-aware pushes) and ``record``
(demonstrations through LeRobot's dataset writer). The robot interface on top of it is
``afa.robots.kuka_twin``.
"""

from afa.sim.kuka.assets import JOINTS
from afa.sim.kuka.env import FPS, HOME_DEG, KukaSim, on_target
from afa.sim.kuka.layout import DOMAINS, POS_TOL, TARGET, YAW_TOL_DEG, Layout, sample_layout, yaw_error
from afa.sim.kuka.record import (
    CAMERA_KEYS,
    DEMO_SEED,
    MAX_STEPS,
    ROBOT_TYPE,
    TASK,
    VIEWS,
    expert_success,
    record_demos,
    run_expert,
)
from afa.sim.kuka.scene import CAMERAS

__all__ = ["JOINTS", "FPS", "HOME_DEG", "KukaSim", "on_target", "DOMAINS", "POS_TOL", "TARGET", "YAW_TOL_DEG",
           "Layout", "sample_layout", "yaw_error", "CAMERA_KEYS", "DEMO_SEED", "MAX_STEPS", "ROBOT_TYPE", "TASK", "VIEWS",
           "expert_success", "record_demos", "run_expert", "CAMERAS"]
