"""The KUKA pushing twin as a LeRobot robot: the arm's joint names, errors, the deploy loop closing the loop,
and a recording through LeRobot's dataset writer read back with the same names and frames."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot.robots.robot import Robot  # noqa: E402

from afa.robots.deploy import _parser, run_loop  # noqa: E402
from afa.robots.twin import KukaTwin, KukaTwinConfig, make_kuka_twin  # noqa: E402

NAMES = [f"lbr_iiwa_joint_{k}.pos" for k in range(1, 8)]


def test_kuka_twin_is_a_lerobot_robot_with_the_arms_joint_names():
    robot = make_kuka_twin("id", 0, 0, cameras=("top", "front"), height=32, width=40)
    assert isinstance(robot, Robot) and isinstance(robot, KukaTwin)
    assert list(robot.action_features) == NAMES
    assert list(robot.observation_features) == [*NAMES, "top", "front"]
    assert robot.observation_features["top"] == (32, 40, 3) and robot.observation_features["front"] == (32, 40, 3)
    with pytest.raises(RuntimeError, match="not connected"):
        robot.get_observation()
    robot.connect()
    obs = robot.get_observation()
    assert obs["front"].dtype == np.uint8 and obs["front"].shape == (32, 40, 3) and isinstance(obs[NAMES[3]], float)
    np.testing.assert_allclose([obs[k] for k in NAMES], robot.sim.joints)
    with pytest.raises(ValueError, match="lacks"):
        robot.send_action({NAMES[0]: 0.0})
    sent = robot.send_action({k: obs[k] for k in NAMES})
    assert list(sent) == NAMES
    robot.disconnect()
    assert robot.result["steps"] == 1 and robot.result["score"] == 0.0 and not robot.result["success"]
    with pytest.raises(ValueError, match="cameras"):
        KukaTwin(KukaTwinConfig(views=("wrist",)))
    assert _parser().parse_args(["--policy", "p.pt", "--robot", "kuka"]).robot == "kuka"


def test_deploy_loop_closes_the_loop_on_the_kuka_twin():
    """run_loop (the code that drives a real arm) with the scripted expert as the runner: the block ends on target."""
    from afa.sim.kuka.expert import Expert

    robot = make_kuka_twin("ood", 0, 2, cameras=())
    state = {}

    def runner(obs):
        if "expert" not in state:
            state["expert"] = Expert(robot.sim)
        return dict(zip(NAMES, state["expert"].act().tolist()))

    actions = run_loop(robot, runner, 10, 120, clock=lambda: 0.0, sleep=lambda _s: None)
    assert len(actions) == 120 and not robot.is_connected
    assert robot.result["success"] and robot.result["score"] == 1.0
    assert robot.result["pos_error"] < 0.02 and abs(robot.result["yaw_error_deg"]) < 10


def test_recording_has_the_arms_names_and_the_deployed_frames(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from afa.robots.importer import _hwc_uint8
    from afa.sim.kuka import DEMO_SEED, ROBOT_TYPE, record_demos

    root = tmp_path / "kuka_push"
    stats = record_demos(root, n_episodes=1, height=32, width=32, cameras=("top",))
    ds = LeRobotDataset("local/kuka_push", root=root, return_uint8=True)
    assert ds.meta.robot_type == ROBOT_TYPE and ds.meta.fps == 10 and len(ds) == stats["frames"] > 20
    assert ds.meta.features["observation.state"]["names"] == NAMES == ds.meta.features["action"]["names"]
    assert (root / "afa_masks.h5").is_file()
    robot = make_kuka_twin("id", DEMO_SEED, stats["layout_rollouts"][0], cameras=("top",), height=32, width=32)
    robot.connect()
    first = robot.get_observation()["top"]
    robot.disconnect()
    np.testing.assert_array_equal(_hwc_uint8(ds[0]["observation.images.top"]), first)
