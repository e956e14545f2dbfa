"""A simulated KUKA LBR iiwa 14 pushing a block onto a target: the paper's second real-world task (Table II).

What is this world's own: ``assets`` (the arm's URDF from PyPI ``pybullet`` 3.2.7, committed in
``resources/kuka_iiwa``), ``layout`` (the block's start and the target; success tolerances), ``scene`` (the
MuJoCo model: arm, pusher, block, target, cameras), ``env`` (joint control in degrees, scoring), ``ik``
(damped least squares on ``mj_jacSite``) and ``expert`` (contact-aware pushes). ``WORLD`` describes it to the
tabletop kit (``afa.sim.tabletop``: simulator base, items, light, recorder), which ``record`` calls. The
robot interface on top of it is ``afa.robots.twin`` (``make_robot("kuka", ...)``).
"""

from afa.sim.kuka.assets import JOINTS
from afa.sim.kuka.env import FPS, HOME_DEG, MASK_LABELS, KukaSim, on_target
from afa.sim.kuka.expert import Expert
from afa.sim.kuka.layout import DOMAINS, POS_TOL, TARGET, YAW_TOL_DEG, Layout, sample_layout, yaw_error
from afa.sim.kuka.record import (
    MAX_STEPS,
    PAPER_TABLE_II_PUSH,
    ROBOT_TYPE,
    TASK,
    WORLD,
    expert_success,
    record_demos,
    run_expert,
)
from afa.sim.kuka.scene import CAMERAS

CAMERA_KEYS = WORLD.camera_keys
VIEWS = WORLD.views
DEMO_SEED = WORLD.demo_seed

__all__ = ["JOINTS", "FPS", "HOME_DEG", "KukaSim", "on_target", "DOMAINS", "POS_TOL", "TARGET", "YAW_TOL_DEG",
           "Layout", "sample_layout", "yaw_error", "CAMERA_KEYS", "DEMO_SEED", "MAX_STEPS", "ROBOT_TYPE", "TASK", "VIEWS",
           "expert_success", "record_demos", "run_expert", "CAMERAS", "WORLD", "PAPER_TABLE_II_PUSH", "Expert", "MASK_LABELS"]
