import numpy as np
import pytest

from afa.envs.perturb import DOMAINS, LIGHTING_RANGES, sample_scene
from afa.envs.textures import TEXTURES, make_texture

# MetaWorld's scripted policies warn on every action beyond [-1, 1] (the env clips)
pytestmark = pytest.mark.filterwarnings("ignore:Constant")


def test_lighting_samples_stay_in_the_paper_ranges():
    for i in range(200):
        s = sample_scene("lighting", i)
        assert s.texture is None
        for key, ranges in LIGHTING_RANGES.items():
            vals = np.asarray(getattr(s, f"light_{key}"))
            assert vals.shape == (3, 3)
            for axis, (lo, hi) in enumerate(ranges):
                assert np.all(vals[:, axis] >= lo) and np.all(vals[:, axis] < hi), (key, axis)
    assert LIGHTING_RANGES["diffuse"][0] == (0.3, 1.0) and LIGHTING_RANGES["specular"][0] == (0.1, 0.5)
    assert LIGHTING_RANGES["pos"] == ((-2, 2), (-2, 2), (0.5, 3)) and LIGHTING_RANGES["dir"][2] == (-1, 0)


def test_scenes_are_pure_functions_of_domain_and_index():
    for d in DOMAINS:
        assert sample_scene(d, 5) == sample_scene(d, 5)
        assert sample_scene(d, 5).to_dict()["domain"] == d
    assert sample_scene("lighting", 0) != sample_scene("lighting", 1)
    assert sample_scene("id", 3).to_dict()["texture"] is None
    assert {sample_scene("texture", i).texture for i in range(30)} == set(TEXTURES)
    with pytest.raises(ValueError, match="lighting"):
        sample_scene("weather", 0)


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


def test_lighting_changes_pixels_and_restores(box_env):
    box_env.reset("eval", 0)
    before = box_env.render()
    lights = box_env.model.light_pos.copy(), box_env.model.light_diffuse.copy()
    box_env.apply_scene(sample_scene("lighting", 0))
    lit = box_env.render()
    assert np.abs(lit.astype(int) - before).mean() > 2
    assert np.all(box_env._renderer.scene.flags[:2] >= 0)
    box_env.restore_scene()
    np.testing.assert_array_equal(box_env.model.light_pos, lights[0])
    np.testing.assert_array_equal(box_env.model.light_diffuse, lights[1])
    np.testing.assert_array_equal(box_env.render(), before)


def test_texture_changes_pixels_and_restores(box_env):
    import mujoco

    box_env.reset("eval", 0)
    before = box_env.render()
    tex_before = box_env.model.tex_data.copy()
    box_env.apply_scene(sample_scene("texture", 0))
    textured = box_env.render()
    table = box_env.segmentation() == 0
    diff = np.abs(textured.astype(int) - before).sum(-1)
    assert diff[table].mean() > 10  # the table changed ...
    assert diff[box_env.segmentation() == 1].mean() < diff[table].mean()  # ... far more than the robot
    box_env.apply_scene(sample_scene("texture", 1))  # a second scene replaces, never stacks
    box_env.restore_scene()
    np.testing.assert_array_equal(box_env.model.tex_data, tex_before)
    np.testing.assert_array_equal(box_env.render(), before)
    assert mujoco.mj_name2id(box_env.model, mujoco.mjtObj.mjOBJ_TEXTURE, "T_table") >= 0
