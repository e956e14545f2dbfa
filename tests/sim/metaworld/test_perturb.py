"""Scenes of the out-of-domain families against the simulator: purity, pairing, coverage, pixels."""

from dataclasses import replace

import numpy as np
import pytest

from afa.sim.metaworld import TASKS
from afa.sim.metaworld.perturb import (
    CAMERA_SHIFT_M,
    CAMERA_TURN_DEG,
    DOMAINS,
    LIGHTING_RANGES,
    TEXTURE_SEED_STRIDE,
    sample_scene,
    turned_quat,
)
from afa.sim.metaworld.textures import TEXTURES, make_texture

# MetaWorld's scripted policies warn on every action beyond [-1, 1] (the env clips)
pytestmark = pytest.mark.filterwarnings("ignore:Constant")
TASK = "box-close-v3"


def test_lighting_samples_stay_in_the_paper_ranges():
    for i in range(200):
        s = sample_scene("lighting", TASK, i % 5, i)
        assert s.texture is None and s.camera is None and s.distractors == ()
        for key, ranges in LIGHTING_RANGES.items():
            vals = np.asarray(getattr(s, f"light_{key}"))
            assert vals.shape == (3, 3)
            for axis, (lo, hi) in enumerate(ranges):
                assert np.all(vals[:, axis] >= lo) and np.all(vals[:, axis] < hi), (key, axis)
    assert LIGHTING_RANGES["diffuse"][0] == (0.3, 1.0) and LIGHTING_RANGES["specular"][0] == (0.1, 0.5)
    assert LIGHTING_RANGES["pos"] == ((-2, 2), (-2, 2), (0.5, 3)) and LIGHTING_RANGES["dir"][2] == (-1, 0)


def test_scenes_are_pure_functions_that_differ_across_seeds_and_tasks():
    for d in DOMAINS:
        a = sample_scene(d, TASK, 2, 5)
        assert a == sample_scene(d, TASK, 2, 5)  # what two policies of seed 2 meet at rollout 5
        assert a.to_dict()["domain"] == d and (a.seed, a.rollout, a.task) == (2, 5, TASK)
        if d == "id":
            continue
        key = lambda s: {k: v for k, v in s.to_dict().items() if k not in ("seed", "task")}  # noqa: E731
        assert key(a) != key(sample_scene(d, TASK, 3, 5)), d  # another seed: another scene
        assert key(a) != key(sample_scene(d, "drawer-open-v3", 2, 5)), d  # another task: another scene
        assert key(a) != key(sample_scene(d, TASK, 2, 6)), d
    # the lighting domain had the texture domain's blind spot: one scene per rollout index for every
    # seed and task; now 5 seeds x 10 tasks give 50 distinct lightings at every rollout
    assert len({sample_scene("lighting", t, s, 0).light_pos for t in TASKS for s in range(5)}) == 50
    assert sample_scene("id", TASK, 0, 3).to_dict()["texture"] is None
    with pytest.raises(ValueError, match="distractors"):
        sample_scene("weather", TASK, 0, 0)
    with pytest.raises(ValueError, match="box-close-v3"):
        sample_scene("texture", "box-close-v2", 0, 0)
    with pytest.raises(ValueError, match="seed"):
        sample_scene("texture", TASK, -1, 0)
    with pytest.raises(ValueError, match="rollout"):
        sample_scene("texture", TASK, 0, 1.5)


@pytest.mark.parametrize("domain", ["texture", "combined"])
def test_every_texture_appears_over_realistic_grids(domain):
    for task in TASKS:
        tex = {(s, r): sample_scene(domain, task, s, r).texture for s in range(5) for r in range(30)}
        # the paper's grid (5 seeds x 25 rollouts) and already 2 seeds x 25 rollouts see all 30 textures
        assert {tex[s, r] for s in range(5) for r in range(25)} == set(TEXTURES), task
        assert {tex[s, r] for s in range(2) for r in range(25)} == set(TEXTURES), task
        for s in range(5):  # any seed's first 30 rollouts see every texture once
            assert sorted(tex[s, r] for r in range(30)) == sorted(TEXTURES), (task, s)
        for r in range(30):  # seeds never share a texture at the same rollout
            assert len({tex[s, r] for s in range(5)}) == 5, (task, r)
        # a small run (2 seeds x 3 rollouts, as config.yaml) sees 6 distinct textures
        assert len({tex[s, r] for s in range(2) for r in range(3)}) == 6
    assert np.gcd(TEXTURE_SEED_STRIDE, len(TEXTURES)) == 1
    # the shuffle differs per task
    assert len({tuple(sample_scene("texture", t, 0, r).texture for r in range(30)) for t in TASKS}) == 10


def test_combined_is_lighting_texture_and_distractors_of_the_same_key():
    c = sample_scene("combined", TASK, 1, 4)
    lit, tex, dis = (sample_scene(d, TASK, 1, 4) for d in ("lighting", "texture", "distractors"))
    assert c.light_pos == lit.light_pos and c.light_diffuse == lit.light_diffuse and c.light_dir == lit.light_dir
    assert c.texture == tex.texture and c.distractors == dis.distractors and c.camera is None
    assert 1 <= len(c.distractors) <= 4


def test_camera_offsets_stay_in_their_ranges():
    for i in range(200):
        cam = np.asarray(sample_scene("camera", TASK, i % 3, i).camera)
        assert np.all(np.abs(cam[:3]) <= CAMERA_SHIFT_M) and np.all(np.abs(cam[3:]) <= CAMERA_TURN_DEG)
    # turned_quat against rotation matrices composed independently (R = R0 Ry(pan) Rx(tilt) Rz(roll))
    import mujoco

    q0 = np.array([0.30520839, -0.2308559, -0.55733544, 0.73683825])
    q0 /= np.linalg.norm(q0)

    def mat(q):
        m = np.zeros(9)
        mujoco.mju_quat2Mat(m, q)
        return m.reshape(3, 3)

    def rot(axis, deg):
        c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        r = np.eye(3)
        r[i, i] = r[j, j] = c
        r[i, j], r[j, i] = -s, s
        return r

    want = mat(q0) @ rot(1, 2.0) @ rot(0, -1.5) @ rot(2, 3.0)
    np.testing.assert_allclose(mat(turned_quat(q0, 2.0, -1.5, 3.0)), want, atol=1e-12)


def test_thirty_distinct_licensed_textures():
    assert len(TEXTURES) == 30
    groups = {s.group for s in TEXTURES.values()}
    assert groups == {"wood", "pattern", "image"}
    texs = {n: make_texture(n, 48) for n in TEXTURES}
    for n, t in texs.items():
        assert t.shape == (48, 48, 3) and t.dtype == np.uint8 and t.std() > 3, n
        assert TEXTURES[n].source and TEXTURES[n].licence
    names = list(texs)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.abs(texs[a].astype(int) - texs[b].astype(int)).mean() > 5, (a, b)
    np.testing.assert_array_equal(make_texture("marble", (32, 40)), make_texture("marble", (32, 40)))
    with pytest.raises(ValueError, match="wood_oak"):
        make_texture("plasma", 8)


def _mad(a, b):
    return float(np.abs(a.astype(int) - b.astype(int)).mean())


def test_lighting_changes_pixels_and_restores(box_env):
    m = box_env.model
    box_env.reset("eval", 0)
    before = box_env.render()
    lights = {k: getattr(m, f"light_{k}").copy() for k in ("pos", "dir", "diffuse", "directional", "cutoff")}
    scene = sample_scene("lighting", TASK, 0, 0)
    box_env.apply_scene(scene)  # right after a reset, before any step: directions must already apply
    lit = box_env.render()
    assert _mad(lit, before) > 2
    np.testing.assert_allclose(box_env.data.light_xpos[:3], scene.light_pos)
    d = np.asarray(scene.light_dir)
    np.testing.assert_allclose(box_env.data.light_xdir[:3], d / np.linalg.norm(d, axis=1, keepdims=True))
    assert np.all(m.light_directional[:3] == 0)  # spot lights in the lighting domain
    box_env.restore_scene()
    for k, v in lights.items():
        np.testing.assert_array_equal(getattr(m, f"light_{k}"), v)
    np.testing.assert_array_equal(box_env.render(), before)


# light positions over the paper's range, one scene's other settings kept
POSITIONS = [(-2, -2, 1), (2, -2, 1), (0, 2, 3), (0, 0.6, 0.5), (-1.5, 0.5, 2), (1, 1, 2.5)]


def _position_sweep(env, directional: bool) -> list[float]:
    scene = sample_scene("lighting", TASK, 0, 0)
    images = []
    for p in POSITIONS:
        env.apply_scene(replace(scene, light_pos=(p, p, p)))
        if directional:  # the same scene with MetaWorld's own directional lights
            env.model.light_directional[:3] = 1
        images.append(env.render())
    env.restore_scene()
    return [_mad(a, b) for i, a in enumerate(images) for b in images[i + 1 :]]


def test_light_position_changes_are_visible(box_env):
    """The paper moves the lights; as MetaWorld's directional lights that moves only their shadows.

    Measured at 64 px (shadows on, as in every lighting scene): mean absolute pixel difference over the
    15 pairs of POSITIONS, spot lights 11.4 (min 4.3), directional lights 1.7 (min 0.3).
    Any two of the positions give visibly different images (every pair differs by more than 3).
    """
    box_env.reset("eval", 0)
    spot, directional = _position_sweep(box_env, False), _position_sweep(box_env, True)
    print(f"spot {np.mean(spot):.1f} (min {min(spot):.1f}), directional {np.mean(directional):.1f} "
          f"(min {min(directional):.1f})")  # fmt: skip
    assert np.mean(spot) > 8 and min(spot) > 3
    assert np.mean(spot) > 3 * np.mean(directional)


def test_texture_changes_pixels_and_restores(box_env):
    import mujoco

    box_env.reset("eval", 0)
    before = box_env.render()
    tex_before = box_env.model.tex_data.copy()
    box_env.apply_scene(sample_scene("texture", TASK, 0, 0))
    textured = box_env.render()
    table = box_env.segmentation() == 0
    diff = np.abs(textured.astype(int) - before).sum(-1)
    assert diff[table].mean() > 10  # the table changed ...
    assert diff[box_env.segmentation() == 1].mean() < diff[table].mean()  # ... far more than the robot
    box_env.apply_scene(sample_scene("texture", TASK, 0, 1))  # a second scene replaces, never stacks
    box_env.restore_scene()
    np.testing.assert_array_equal(box_env.model.tex_data, tex_before)
    np.testing.assert_array_equal(box_env.render(), before)
    assert mujoco.mj_name2id(box_env.model, mujoco.mjtObj.mjOBJ_TEXTURE, "T_table") >= 0


def test_camera_scene_moves_the_view_and_restores(box_env):
    m, cam = box_env.model, box_env.camera_id
    box_env.reset("eval", 0)
    before, pose = box_env.render(), (m.cam_pos[cam].copy(), m.cam_quat[cam].copy())
    scene = sample_scene("camera", TASK, 0, 0)
    box_env.apply_scene(scene)
    np.testing.assert_allclose(box_env.data.cam_xpos[cam], pose[0] + scene.camera[:3])  # applied at once
    assert _mad(box_env.render(), before) > 2
    box_env.restore_scene()
    np.testing.assert_array_equal(m.cam_pos[cam], pose[0])
    np.testing.assert_array_equal(m.cam_quat[cam], pose[1])
    np.testing.assert_array_equal(box_env.render(), before)


@pytest.mark.parametrize("domain", ["lighting", "texture", "camera", "distractors", "combined"])
def test_scene_before_or_after_reset_gives_the_same_frame(box_env, domain):
    """Evaluation applies a scene before the reset, the analysis after it: the frames must agree."""
    scene = sample_scene(domain, TASK, 1, 2)
    box_env.reset("eval", 5)
    for _ in range(3):  # a previous episode that moved the arm
        box_env.step(box_env.expert_action())
    box_env.apply_scene(scene)
    a = box_env.reset("eval", 2)
    placed = box_env.distractors
    box_env.restore_scene()
    box_env.reset("eval", 2)
    box_env.apply_scene(scene)
    b = box_env.render_with_masks()
    assert box_env.distractors == placed
    box_env.restore_scene()
    np.testing.assert_array_equal(a.image, b[0])
    np.testing.assert_array_equal(a.mask, b[1])
    np.testing.assert_array_equal(a.distractors, b[2])
