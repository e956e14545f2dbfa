"""The SO-101 twin's scene logic: layouts, clearance, scoring against hand-set states, units, IK, masks."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from afa.sim.so101 import DOMAINS, JOINTS, TwinSim, sample_layout, score_of  # noqa: E402
from afa.sim.so101.env import from_lerobot, to_lerobot  # noqa: E402
from afa.sim.so101.layout import (  # noqa: E402
    BOX_HALF,
    BOX_RADIUS,
    CAN_XY,
    CLEARANCE,
    MAX_DISTRACTORS,
    path_keepout_distance,
)
from afa.sim.tabletop.items import ITEMS  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    with TwinSim(48, 48) as s:
        yield s


def test_layouts_are_pure_functions_and_share_box_poses_across_domains():
    for d in DOMAINS:
        assert sample_layout(d, 3, 7) == sample_layout(d, 3, 7)
    a, b = sample_layout("id", 0, 0), sample_layout("ood", 0, 0)
    assert (a.box_angle, a.box_yaw) == (b.box_angle, b.box_yaw) and not a.items and b.items
    assert sample_layout("id", 0, 1).box_angle != a.box_angle and sample_layout("id", 1, 0).box_angle != a.box_angle
    assert np.linalg.norm(a.box_xy) == pytest.approx(BOX_RADIUS)
    with pytest.raises(ValueError, match="unknown twin domain"):
        sample_layout("night", 0, 0)
    with pytest.raises(ValueError, match="seed"):
        sample_layout("id", -1, 0)


def test_ood_items_are_distinct_and_clear_of_box_can_and_path():
    assert len(ITEMS) == 20 and len({i.name for i in ITEMS}) == 20
    counts = []
    for r in range(60):
        lay = sample_layout("ood", 0, r)
        counts.append(len(lay.items))
        assert 1 <= len(lay.items) <= MAX_DISTRACTORS
        assert len({p.item for p in lay.items}) == len(lay.items)
        for p in lay.items:
            xy, rad = np.array([p.x, p.y]), ITEMS[p.item].radius
            assert np.linalg.norm(xy - lay.box_xy) >= CLEARANCE + rad + BOX_HALF
            assert np.linalg.norm(xy - np.asarray(CAN_XY)) >= CLEARANCE + rad + 0.045
            assert path_keepout_distance(xy, lay.box_xy) >= CLEARANCE + rad
    assert max(counts) > 4  # up to 7 are placed


def test_path_keepout_distance_against_hand_checked_points():
    box = np.array([0.2, 0.0])
    assert path_keepout_distance(np.array([0.1, 0.0]), box) == pytest.approx(0.0)  # on base -> box
    assert path_keepout_distance(np.array([0.1, -0.05]), box) == pytest.approx(0.05)
    assert path_keepout_distance(np.array([-0.05, 0.1]), box) == pytest.approx(0.05)  # 5 cm from can -> base


def test_units_round_trip_and_gripper_scale(sim):
    q = np.array([0.1, -0.2, 0.3, 1.0, -0.5, 0.4])
    v = to_lerobot(sim.model, q)
    assert v[:5] == pytest.approx(np.rad2deg(q[:5]))
    assert from_lerobot(sim.model, v) == pytest.approx(q)
    lo, hi = sim.model.actuator("gripper").ctrlrange
    assert to_lerobot(sim.model, np.r_[np.zeros(5), lo])[5] == pytest.approx(0.0)
    assert to_lerobot(sim.model, np.r_[np.zeros(5), hi])[5] == pytest.approx(100.0)


def _put_box(sim, xyz):
    import mujoco

    a = sim.box_qadr
    sim.data.qpos[a : a + 3] = xyz
    sim.data.qpos[a + 3 : a + 7] = (1, 0, 0, 0)
    sim.data.qvel[:] = 0
    mujoco.mj_forward(sim.model, sim.data)


def test_scores_of_hand_set_states(sim):
    assert (score_of(False, False), score_of(True, False), score_of(True, True)) == (0.0, 0.5, 1.0)
    hold = np.asarray(sim.joints)
    # pushed along the table, never lifted: 0
    sim.reset(sample_layout("id", 0, 0))
    _put_box(sim, (0.15, -0.05, BOX_HALF))
    sim.step(hold)
    assert not sim.lifted and sim.score() == 0.0
    # lifted, then dropped on the table outside the can: 0.5
    _put_box(sim, (0.15, -0.05, 0.12))
    sim.step(hold)
    for _ in range(5):
        sim.step(hold)
    assert sim.lifted and not sim.placed() and sim.box_pos[2] == pytest.approx(BOX_HALF, abs=2e-3)
    assert sim.score() == 0.5
    # dropped into the can: 1
    _put_box(sim, (*CAN_XY, 0.09))
    for _ in range(6):
        sim.step(hold)
    assert sim.placed() and sim.score() == 1.0


def test_ik_reaches_its_targets_by_forward_kinematics(sim):
    import mujoco

    from afa.sim.so101.expert import grasp_point, solve_ik

    scratch = mujoco.MjData(sim.model)
    site = sim.model.site("gripperframe").id
    for target in ([0.2, -0.05, 0.03], [0.15, 0.15, 0.05], [0.0, 0.2, 0.07]):
        solve_ik(sim.model, scratch, np.deg2rad([0, -20, 10, 90, 0]), np.array(target), np.array([0.0, 1.0]),
                 iters=60)
        assert grasp_point(sim.model, scratch) == pytest.approx(target, abs=1e-3)
        approach = scratch.site_xmat[site].reshape(3, 3)[:, 0]
        assert approach @ np.array([0, 0, -1.0]) > np.cos(np.deg2rad(3))


def test_expert_completes_a_layout(sim):
    from afa.sim.so101 import run_expert

    score, steps = run_expert(sim, sample_layout("ood", 0, 2), 80)
    assert score == 1.0 and steps < 80


def test_gravity_feedforward_holds_a_pose_the_bare_targets_sag_from(sim):
    import mujoco

    from afa.sim.so101.expert import gravity_feedforward

    scratch = mujoco.MjData(sim.model)
    sim.reset(sample_layout("id", 0, 0))
    q = np.deg2rad([10.0, -10.0, 20.0, 60.0, 0.0])  # arm reaching out: shoulder and elbow carry its weight
    drift = {}
    for ff in (False, True):
        sim.data.qpos[sim.qadr[:5]] = q
        sim.data.qvel[:] = 0.0
        mujoco.mj_forward(sim.model, sim.data)
        ctrl = q + (gravity_feedforward(sim, scratch, q) if ff else 0.0)
        target = np.concatenate([to_lerobot(sim.model, np.concatenate([ctrl, [0.0]]))[:5], [60.0]])
        for _ in range(10):  # 1 s
            sim.step(target)
        drift[ff] = float(np.rad2deg(np.abs(sim.data.qpos[sim.qadr[:5]] - q)).max())
    assert drift[True] < 0.1 < 1.0 < drift[False], drift  # bare: 1.4 degrees of sag in 1 s


def test_expert_action_is_a_function_of_state_and_phase(sim):
    """No hidden memory: a fresh expert told only the phase (and its step count) acts the same at every step."""
    from afa.sim.so101.expert import Expert

    sim.reset(sample_layout("id", 0, 3))
    expert = Expert(sim)
    for _ in range(40):
        a = expert.act()
        fresh = Expert(sim)
        fresh.phase, fresh.n, fresh.jaw_dir = expert.phase, expert.n - 1, expert.jaw_dir
        assert fresh.act() == pytest.approx(a, abs=1e-9)
        sim.step(a)
        if expert.done:
            break


def test_grasp_faces_the_base_so_its_wrist_roll_is_continuous_in_the_layout(sim):
    """The face the expert grasps is within BOX_YAW_DEG of the box's bearing in every layout: the wrist roll of
    the grasp never jumps by 90 degrees between two nearly identical scenes (a cloned policy would average)."""
    from afa.sim.so101.expert import Expert, _cube_jaw_dir
    from afa.sim.so101.layout import BOX_YAW_DEG

    rel = []
    for r in range(60):
        layout = sample_layout("id", 1000, r)
        sim.reset(layout)
        jaw = _cube_jaw_dir(layout.box_yaw, Expert(sim).reference_jaw(layout.box_angle))
        rel.append((np.rad2deg(np.arctan2(jaw[1], jaw[0]) - layout.box_angle) + 180) % 360 - 180)
    assert max(np.abs(rel)) <= BOX_YAW_DEG + 1e-6 and max(np.abs(rel)) > BOX_YAW_DEG - 5  # the range is used


def test_expert_labels_stay_clean_when_its_executed_actions_are_perturbed(sim):
    """DART recording: the arm runs target + noise (seeded), the callback sees the expert's clean target."""
    from afa.sim.so101 import run_expert

    def episode(noise):
        seen, ran = [], []
        orig = sim.step

        def step(a):
            ran.append(np.asarray(a).copy())
            orig(a)

        sim.step = step
        try:
            run_expert(sim, sample_layout("id", 0, 1), 8, lambda s, a, e: seen.append(a.copy()), noise,
                       np.random.default_rng(7))  # fmt: skip
        finally:
            del sim.step
        return np.array(seen), np.array(ran)

    seen0, ran0 = episode(0.0)
    seen, ran = episode(2.0)
    assert np.array_equal(ran0, seen0)  # no noise: what runs is the label
    d = ran - seen
    assert 0.5 < d[:, :5].std() < 4.0 and np.all(d[:, 5] == 0)  # arm joints perturbed, gripper not
    assert not np.allclose(seen[3:], seen0[3:])  # labels answer the perturbed states
    assert np.array_equal(episode(2.0)[1], ran)  # seeded


def test_masks_label_robot_box_can_and_items(sim):
    sim.reset(sample_layout("ood", 0, 1))
    m = sim.masks("top")
    assert m.shape == (48, 48) and set(np.unique(m)) <= {0, 1, 2, 3, 4}
    assert {1, 2, 3} <= set(np.unique(m))
    assert tuple(f"{j}.pos" for j in JOINTS)[0] == "shoulder_pan.pos"
