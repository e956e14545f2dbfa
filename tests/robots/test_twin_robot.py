"""The twin as a LeRobot robot: the follower's features, errors, and the deploy loop closing the loop."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot.robots.robot import Robot  # noqa: E402

from afa.robots.deploy import run_loop  # noqa: E402
from afa.robots.twin import SO101Twin, SO101TwinConfig, make_twin  # noqa: E402

NAMES = [f"{j}.pos" for j in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")]


def test_twin_is_a_lerobot_robot_with_follower_names():
    robot = make_twin("id", 0, 0, cameras=("top", "wrist"), height=32, width=40)
    assert isinstance(robot, Robot) and isinstance(robot, SO101Twin)
    assert list(robot.action_features) == NAMES
    assert robot.observation_features["top"] == (32, 40, 3) and robot.observation_features["wrist"] == (32, 40, 3)
    with pytest.raises(RuntimeError, match="not connected"):
        robot.get_observation()
    robot.connect()
    obs = robot.get_observation()
    assert obs["top"].dtype == np.uint8 and obs["top"].shape == (32, 40, 3) and isinstance(obs[NAMES[0]], float)
    with pytest.raises(ValueError, match="lacks"):
        robot.send_action({NAMES[0]: 0.0})
    robot.disconnect()
    assert robot.result["steps"] == 0 and robot.result["score"] == 0.0
    with pytest.raises(ValueError, match="cameras"):
        SO101Twin(SO101TwinConfig(views=("side",)))


def test_deploy_loop_closes_the_loop_on_the_twin():
    """run_loop (the code that drives a real arm) with the scripted expert as the runner: the box ends in the can."""
    from afa.sim.so101.expert import Expert

    robot = make_twin("ood", 0, 4, cameras=())
    state = {}

    def runner(obs):
        if "expert" not in state:
            state["expert"] = Expert(robot.sim)
        assert set(NAMES) <= set(obs)
        np.testing.assert_allclose([obs[k] for k in NAMES], robot.sim.joints)  # the observation is the state
        return dict(zip(NAMES, state["expert"].act().tolist()))

    actions = run_loop(robot, runner, 10, 55, clock=lambda: 0.0, sleep=lambda _s: None)
    assert len(actions) == 55 and not robot.is_connected
    assert robot.result == {"score": 1.0, "lifted": True, "placed": True, "steps": 55}


def test_lossless_recording_gives_the_deployed_frames_and_video_does_not(tmp_path):
    """twin.video false: every frame read back through LeRobot's reader and the importer's conversion is the
    frame the twin renders at deployment (same layout, same state); the AV1 video (lerobot-record's default)
    is not, which is why the option exists."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from afa.robots.importer import _hwc_uint8
    from afa.sim.so101 import DEMO_SEED, record_demos

    stats = {}
    for video in (False, True):
        root = tmp_path / f"video{int(video)}" / "so101_twin"
        stats[video] = record_demos(root, n_episodes=1, height=48, width=48, cameras=("top",), video=video)
        ds = LeRobotDataset("local/so101_twin", root=root, return_uint8=True)
        assert ds.meta.features["observation.images.top"]["dtype"] == ("video" if video else "image")
        frames = [_hwc_uint8(ds[i]["observation.images.top"]) for i in (0, len(ds) - 1)]
        robot = make_twin("id", DEMO_SEED, stats[video]["layout_rollouts"][0], cameras=("top",), height=48, width=48)
        robot.connect()
        first = robot.get_observation()["top"]
        robot.disconnect()
        if video:
            assert not np.array_equal(frames[0], first)  # the codec changed the frame
        else:
            np.testing.assert_array_equal(frames[0], first)
            assert frames[1].shape == (48, 48, 3) and not np.array_equal(frames[1], first)  # the arm moved
    assert stats[False]["video"] is False and stats[False]["frames"] == stats[True]["frames"]
