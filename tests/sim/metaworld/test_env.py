"""The env against the simulator itself: orientation, masks, layouts, determinism."""

import numpy as np
import pytest

from afa.sim.metaworld import EnvConfig, VisuomotorEnv

# MetaWorld's scripted policies warn on every action beyond [-1, 1] (the env clips)
pytestmark = pytest.mark.filterwarnings("ignore:Constant")


def project(env, point):
    """Pixel (row, col) of a world point in the env's image, by the pinhole model of its camera.

    MuJoCo cameras look along -z with x right and y up; MetaWorld's corner cameras are mounted rolled by
    180 degrees, which the env undoes by rotating the image, so the prediction is rotated the same way.
    """
    m, d = env.model, env.data
    cam = env.model.camera(env.cfg.camera).id
    pos, rot = d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3)
    x, y, z = rot.T @ (np.asarray(point) - pos)
    size = env.cfg.image_size
    f = 0.5 * size / np.tan(np.deg2rad(m.cam_fovy[cam]) / 2)
    r, c = size / 2 - f * y / -z, size / 2 + f * x / -z
    if env._upside_down:
        r, c = size - 1 - r, size - 1 - c
    return int(round(r)), int(round(c))


# camera-domain offsets at the corners of their ranges (metres, degrees): the image must stay upright
CAMERA_CORNERS = [(0.03, -0.03, 0.03, 3.0, -3.0, 3.0), (-0.03, 0.03, -0.03, -3.0, 3.0, -3.0)]


@pytest.mark.parametrize("camera", [None, *CAMERA_CORNERS, "sampled"])
def test_orientation_and_masks_match_the_geometry(box_env, camera):
    from afa.sim.metaworld.perturb import Scene, sample_scene

    if camera == "sampled":
        box_env.apply_scene(sample_scene("camera", "box-close-v3", 0, 0))
    elif camera is not None:
        box_env.apply_scene(Scene("camera", "box-close-v3", 0, 0, camera=camera))
    try:
        _check_orientation(box_env, box_env.reset("train", 0), top_rows=8 if camera is None else 16)
    finally:
        box_env.restore_scene()


def _check_orientation(box_env, obs, top_rows):
    mask = obs.mask
    assert obs.image.shape == (64, 64, 3) and obs.image.dtype == np.uint8
    assert mask.shape == (64, 64) and set(np.unique(mask)) == {0, 1, 2}
    # centres of the visible robot / object geoms land on robot / object pixels; they would not in a
    # 180-degree-rotated or mirrored image
    m, d = box_env.model, box_env.data
    labels = box_env._geom_labels
    visible = (m.geom_group < 3) & (m.geom_rgba[:, 3] > 0)
    pts = []
    for label in (1, 2):
        p = [project(box_env, d.geom_xpos[g]) for g in np.nonzero(visible & (labels == label))[0]]
        p = [(r, c, label) for r, c in p if 1 <= r < 63 and 1 <= c < 63]
        assert len(p) >= (3 if label == 1 else 2)  # box-close's object of interaction is the lid: 2 geoms
        pts += p

    def hits(mk, label):
        return np.mean([(mk[r - 1 : r + 2, c - 1 : c + 2] == lb).any() for r, c, lb in pts if lb == label])

    for label in (1, 2):
        assert hits(mask, label) >= 0.7, label
    # pooled over robot and objects (an object near the image's centre line hits when mirrored as well)
    score = sum(hits(mask, lb) for lb in (1, 2))
    assert score > sum(hits(mask[::-1, ::-1], lb) for lb in (1, 2))
    assert score > sum(hits(mask[:, ::-1], lb) for lb in (1, 2))
    # upright: what is higher in the world is higher in the image (the camera is not rolled)
    hand = d.body("hand").xpos
    r_low, c_low = project(box_env, hand - [0, 0, 0.1])
    r_high, c_high = project(box_env, hand + [0, 0, 0.1])
    assert r_high < r_low - 3 and abs(c_high - c_low) < abs(r_high - r_low)
    # the arm enters from the top right of this view (a turned camera may lower it a little)
    rows, cols = np.nonzero(mask == 1)
    assert cols.mean() > 32 and (mask[:top_rows] == 1).any()
    # robot pixels of the image are the Sawyer's red
    rgb = obs.image[mask == 1].astype(float).mean(0)
    assert rgb[0] > 1.5 * rgb[1] and rgb[0] > 1.5 * rgb[2]


def test_proprio_is_hand_and_gripper_only(box_env):
    obs = box_env.reset("train", 1)
    assert obs.proprio.shape == (4,) and obs.proprio.dtype == np.float32
    np.testing.assert_allclose(obs.proprio[:3], box_env.data.body("hand").xpos, atol=1e-5)
    assert 0 <= obs.proprio[3] <= 1


def test_layouts_differ_across_episodes_and_splits(box_env):
    layouts, images = {}, {}
    for split, index in [("train", 0), ("train", 1), ("eval", 0), ("eval", 1)]:
        obs = box_env.reset(split, index)
        layouts[split, index] = box_env.layout.copy()
        images[split, index] = obs.image
    keys = list(layouts)
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            assert not np.allclose(layouts[a], layouts[b]), (a, b)
            assert not np.array_equal(images[a], images[b]), (a, b)


def test_reset_is_a_pure_function_of_split_and_index(box_env):
    first = box_env.reset("train", 3)
    layout = box_env.layout.copy()
    for _ in range(5):  # history that must not leak into the next episode
        box_env.step(box_env.expert_action())
    box_env.reset("eval", 7)
    again = box_env.reset("train", 3)
    np.testing.assert_array_equal(layout, box_env.layout)
    np.testing.assert_array_equal(first.image, again.image)
    np.testing.assert_array_equal(first.proprio, again.proprio)


def test_two_envs_give_bit_identical_rollouts():
    cfg = EnvConfig("button-press-wall-v3", image_size=48, shadows=False)
    runs = []
    for _ in range(2):
        with VisuomotorEnv(cfg) as env:
            obs = env.reset("eval", 2)
            frames, actions = [obs.image], []
            for _ in range(8):
                a = env.expert_action()
                obs, _ = env.step(a)
                frames.append(obs.image)
                actions.append(a)
            runs.append((np.stack(frames), np.stack(actions)))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert np.all(np.abs(runs[0][1]) <= 1)


def test_step_before_reset_raises():
    with VisuomotorEnv(EnvConfig("drawer-open-v3", image_size=32, shadows=False)) as env:
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.zeros(4))


def test_missing_gl_backend_names_the_fix():
    import os
    import subprocess
    import sys

    code = (
        "from afa.sim.metaworld import EnvConfig, VisuomotorEnv\n"
        "env = VisuomotorEnv(EnvConfig('drawer-open-v3', image_size=32))\n"
        "try:\n    env.render()\nexcept Exception as e:\n    print(type(e).__name__, e)\n"
    )
    envvars = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    envvars["MUJOCO_GL"] = "glfw"  # no display here: context creation must fail
    out = subprocess.run([sys.executable, "-c", code], env=envvars, capture_output=True, text=True).stdout
    assert out.startswith("GLBackendError")
    assert "MUJOCO_GL=egl" in out and "libegl1" in out and "libosmesa6" in out
