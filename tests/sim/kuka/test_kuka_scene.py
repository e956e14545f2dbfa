"""The KUKA pushing twin: the model's joints, layouts, clearance, scoring of hand-set poses, IK, the expert."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from afa.sim.kuka import (  # noqa: E402
    DOMAINS,
    JOINTS,
    POS_TOL,
    TARGET,
    YAW_TOL_DEG,
    KukaSim,
    on_target,
    run_expert,
    sample_layout,
    yaw_error,
)
from afa.sim.kuka.layout import (  # noqa: E402
    BLOCK_HALF,
    CLEARANCE,
    MAX_DISTRACTORS,
    START_RADIUS,
    START_YAW_DEG,
    corridor_distance,
)
from afa.sim.tabletop.items import ITEMS  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    with KukaSim(48, 48) as s:
        yield s


def test_model_loads_with_seven_joints_and_the_pusher(sim):
    import mujoco

    m = sim.model
    hinges = [m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    assert tuple(hinges) == JOINTS == tuple(f"lbr_iiwa_joint_{k}" for k in range(1, 8))
    assert m.nu == 7 and m.nmesh == 8
    # the iiwa 14 R820's link lengths: 0.36 / 0.42 / 0.40 m from the URDF's joint origins
    data = mujoco.MjData(m)
    mujoco.mj_kinematics(m, data)
    z = {k: data.xpos[m.body(f"lbr_iiwa_link_{k}").id][2] for k in (2, 4, 6)}
    assert (z[2], z[4] - z[2], z[6] - z[4]) == pytest.approx((0.36, 0.42, 0.40), abs=1e-6)
    pusher = m.geom("pusher")
    assert m.body(pusher.bodyid[0]).name == "lbr_iiwa_link_7" and pusher.contype[0] == 1
    arm_contacts = [i for i in range(m.ngeom) if m.geom(i).name.startswith("arm_geom") and m.geom_contype[i]]
    assert not arm_contacts  # only the pusher touches the world


def test_layouts_are_pure_functions_and_share_start_poses_across_domains():
    for d in DOMAINS:
        assert sample_layout(d, 3, 7) == sample_layout(d, 3, 7)
    a, b = sample_layout("id", 0, 0), sample_layout("ood", 0, 0)
    assert (a.block_x, a.block_y, a.block_yaw) == (b.block_x, b.block_y, b.block_yaw) and not a.items and b.items
    assert a.light != b.light and sample_layout("lighting", 0, 0).items == ()
    assert sample_layout("id", 0, 1).block_x != a.block_x and sample_layout("id", 1, 0).block_x != a.block_x
    for e in range(50):
        lay = sample_layout("id", 0, e)
        r = np.hypot(lay.block_x - TARGET[0], lay.block_y - TARGET[1])
        assert START_RADIUS[0] <= r <= START_RADIUS[1] and abs(np.rad2deg(lay.block_yaw)) <= START_YAW_DEG
    with pytest.raises(ValueError, match="unknown pushing domain"):
        sample_layout("night", 0, 0)
    with pytest.raises(ValueError, match="seed"):
        sample_layout("id", -1, 0)


def test_distractors_are_distinct_and_clear_of_the_block_sweep():
    counts = []
    for e in range(40):
        lay = sample_layout("ood", 0, e)
        counts.append(len(lay.items))
        assert 1 <= len(lay.items) <= MAX_DISTRACTORS and len({p.item for p in lay.items}) == len(lay.items)
        for p in lay.items:
            xy, rad = np.array([p.x, p.y]), ITEMS[p.item].radius
            assert corridor_distance(xy, lay.block_xy) >= CLEARANCE + rad + np.hypot(*BLOCK_HALF[:2])
    assert max(counts) > 4


@pytest.mark.parametrize(
    ("dx", "dy", "yaw_deg", "inside"),
    [
        (0.0, 0.0, 0.0, True),
        (0.014, 0.014, 0.0, True),  # 19.8 mm < 20 mm
        (0.015, 0.015, 0.0, False),  # 21.2 mm
        (0.0, 0.0, 9.9, True),
        (0.0, 0.0, -10.1, False),
        (0.0, 0.0, 180.0, True),  # the block repeats every 180 degrees
        (0.0, 0.0, 171.0, True),
        (0.0, 0.0, 95.0, False),
        (0.01, 0.0, 169.0, False),
    ],
)
def test_success_tolerance_on_hand_set_poses(dx, dy, yaw_deg, inside):
    assert (POS_TOL, YAW_TOL_DEG) == (0.02, 10.0)
    assert on_target(TARGET[0] + dx, TARGET[1] + dy, np.deg2rad(yaw_deg)) is inside


def test_yaw_error_folds_by_half_turns():
    assert yaw_error(np.deg2rad(30)) == pytest.approx(np.deg2rad(-30))
    assert yaw_error(np.deg2rad(170)) == pytest.approx(np.deg2rad(10))
    assert yaw_error(np.deg2rad(-100)) == pytest.approx(np.deg2rad(-80))


def test_sim_scores_the_state_it_is_in(sim):
    sim.reset(sample_layout("id", 0, 0))
    assert sim.t == 0 and not sim.success()
    adr = sim.block_qadr
    sim.data.qpos[adr : adr + 7] = [TARGET[0] + 0.01, TARGET[1], BLOCK_HALF[2], np.cos(0.05), 0, 0, np.sin(0.05)]
    assert sim.success() and sim.score() == 1.0
    sim.data.qpos[adr + 2] = 0.2  # lifted off the table
    assert not sim.success()


def test_ik_reaches_a_pose_by_forward_kinematics(sim):
    import mujoco

    from afa.sim.kuka.ik import solve_ik

    sim.reset(sample_layout("id", 0, 0))
    scratch = mujoco.MjData(sim.model)
    target = np.array([0.55, -0.12, 0.03])
    rest = np.deg2rad(sim.joints)
    q = solve_ik(sim.model, scratch, sim.qadr, sim.dadr, rest, target, rest)
    scratch.qpos[sim.qadr] = q
    mujoco.mj_kinematics(sim.model, scratch)
    site = sim.model.site("tip").id
    assert np.linalg.norm(scratch.site_xpos[site] - target) < 2e-3
    assert scratch.site_xmat[site].reshape(3, 3)[:, 2] @ np.array([0, 0, -1.0]) > np.cos(np.deg2rad(1.0))


@pytest.mark.parametrize("episode", [0, 7])
def test_expert_pushes_the_block_onto_the_target(sim, episode):
    score, steps = run_expert(sim, sample_layout("ood", 0, episode))
    assert score == 1.0 and steps < 150


def test_rendering_gives_both_cameras_and_masks(sim):
    sim.reset(sample_layout("ood", 0, 1))
    for cam in ("top", "front"):
        img = sim.render(cam)
        assert img.shape == (48, 48, 3) and img.dtype == np.uint8 and img.std() > 5
    labels = set(np.unique(sim.masks("top")).tolist())
    assert {0, 2, 3} <= labels  # scene, block, target seen from above
    sim.reset(sample_layout("id", 0, 1))
    assert (sim.render("top") >= 250).mean() < 0.05  # the in-domain light does not wash the frame out
