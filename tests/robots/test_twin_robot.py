"""Both tabletop twins as LeRobot robots (one class, ``afa.robots.twin.TwinRobot``, one registered config per
world): the arm's joint names, errors, the deploy loop closing the loop with the world's expert, and a
recording through LeRobot's writer read back with the same names and the frames the twin renders."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot.robots.robot import Robot  # noqa: E402

from afa.robots.deploy import _parser, run_loop  # noqa: E402
from afa.robots.twin import KukaTwinConfig, SO101TwinConfig, TwinRobot, make_robot  # noqa: E402

SO101 = [f"{j}.pos" for j in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")]
KUKA = [f"lbr_iiwa_joint_{k}.pos" for k in range(1, 8)]
#: world -> (joint names, cameras, its config class, a scene the expert solves and its steps, what it ends with)
WORLDS = {
    "twin": (SO101, ("top", "wrist"), SO101TwinConfig, ("ood", 0, 4), 55, {"lifted": True, "placed": True}),
    "kuka": (KUKA, ("top", "front"), KukaTwinConfig, ("ood", 0, 2), 120, {"success": True}),
}


def _expert(world: str, sim):
    from afa.sim.tabletop import get_world

    return get_world(world).make_expert(sim)


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_twin_is_a_lerobot_robot_with_the_arms_joint_names(world):
    names, cameras, config_class, *_ = WORLDS[world]
    robot = make_robot(world, "id", 0, 0, cameras=cameras, height=32, width=40)
    assert isinstance(robot, Robot) and isinstance(robot, TwinRobot) and isinstance(robot.config, config_class)
    assert list(robot.action_features) == names
    assert list(robot.observation_features) == [*names, *cameras]
    assert all(robot.observation_features[c] == (32, 40, 3) for c in cameras)
    with pytest.raises(RuntimeError, match="not connected"):
        robot.get_observation()
    robot.connect()
    obs = robot.get_observation()
    assert all(obs[c].dtype == np.uint8 and obs[c].shape == (32, 40, 3) for c in cameras)
    assert isinstance(obs[names[3]], float)
    np.testing.assert_allclose([obs[k] for k in names], robot.sim.joints)
    with pytest.raises(ValueError, match="lacks"):
        robot.send_action({names[0]: 0.0})
    assert list(robot.send_action({k: obs[k] for k in names})) == names
    robot.disconnect()
    assert robot.result["steps"] == 1 and robot.result["score"] == 0.0
    with pytest.raises(ValueError, match="cameras"):
        TwinRobot(config_class(views=("side",)))
    assert _parser().parse_args(["--policy", "p.pt", "--robot", world]).robot == world


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_deploy_loop_closes_the_loop_on_the_twin(world):
    """run_loop (the code that drives a real arm) with the world's scripted expert as the runner: the task done."""
    names, _, _, scene, steps, ends = WORLDS[world]
    robot = make_robot(world, *scene, cameras=())
    state = {}

    def runner(obs):
        state.setdefault("expert", _expert(world, robot.sim))
        np.testing.assert_allclose([obs[k] for k in names], robot.sim.joints)  # the observation is the state
        return dict(zip(names, state["expert"].act().tolist()))

    actions = run_loop(robot, runner, 10, steps, clock=lambda: 0.0, sleep=lambda _s: None)
    assert len(actions) == steps and not robot.is_connected
    assert robot.result["score"] == 1.0 and robot.result["steps"] == steps
    assert {k: robot.result[k] for k in ends} == ends


def _record_and_deploy(world: str, root, size: int, video: bool):
    """One recorded episode read back through LeRobot's reader and the importer's conversion (first and last
    frame), and the frame the twin renders at deployment on the same layout."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from afa.robots.importer import _hwc_uint8
    from afa.sim.tabletop import get_world, record_demos

    w = get_world(world)
    stats = record_demos(w, root, n_episodes=1, height=size, width=size, cameras=("top",), video=video)
    ds = LeRobotDataset(f"local/{w.dataset}", root=root, return_uint8=True)
    assert ds.meta.robot_type == w.robot_type and ds.meta.fps == 10 and len(ds) == stats["frames"] > 5
    assert ds.meta.features["observation.state"]["names"] == WORLDS[world][0] == ds.meta.features["action"]["names"]
    assert ds.meta.features["observation.images.top"]["dtype"] == ("video" if video else "image")
    assert (root / "afa_masks.h5").is_file() and stats["video"] is video
    frames = [_hwc_uint8(ds[i]["observation.images.top"]) for i in (0, len(ds) - 1)]
    robot = make_robot(world, "id", w.demo_seed, stats["layout_rollouts"][0], cameras=("top",), height=size,
                       width=size)
    robot.connect()
    first = robot.get_observation()["top"]
    robot.disconnect()
    return stats, frames, first


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_lossless_recording_gives_the_deployed_frames(world, tmp_path):
    """{world}.video false: every frame read back is the frame the twin renders at deployment (same layout,
    same state)."""
    _, (start, end), first = _record_and_deploy(world, tmp_path / world, 32, video=False)
    np.testing.assert_array_equal(start, first)
    assert end.shape == (32, 32, 3) and not np.array_equal(end, first)  # the arm moved


def test_video_recording_does_not_give_the_deployed_frames(tmp_path):
    """twin.video true: the AV1 video (lerobot-record's default) changes the frames (the same scene, close but not
    equal), which is why the option exists."""
    _, (start, _), first = _record_and_deploy("twin", tmp_path / "so101_twin", 48, video=True)
    assert not np.array_equal(start, first)
    assert np.abs(start.astype(int) - first).mean() < 10
