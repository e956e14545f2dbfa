import numpy as np
import pytest

from afa.sim.metaworld import EnvConfig
from afa.sim.scenes import DISTRACTOR_COLOUR, MASK_COLOURS, draw_scenes, overlay_mask, texture_contact_sheet

pytestmark = pytest.mark.filterwarnings("ignore:Constant")


def test_draw_scenes_writes_a_pdf(tmp_path):
    out = tmp_path / "fig_scenes.pdf"
    draw_scenes([EnvConfig("drawer-open-v3", image_size=48, shadows=False)], out, n_per_domain=1)
    data = out.read_bytes()
    assert data.startswith(b"%PDF") and len(data) > 5000
    assert [p.name for p in tmp_path.iterdir()] == ["fig_scenes.pdf"]  # no temporary left behind
    with pytest.raises(ValueError, match="distractors"):
        draw_scenes([EnvConfig("drawer-open-v3", image_size=48)], out, domains=["id", "fog"])


def test_figure_frames_are_the_evaluation_first_frames():
    """Every domain's figure frame is rollout r's first frame as the evaluation's scheduler makes it: its scene
    and its layout index for (seed, rollout), which for a seed other than 0 is not layout r."""
    from afa.evaluation.lockstep import SlotScheduler
    from afa.sim.metaworld import VisuomotorEnv
    from afa.sim.metaworld.perturb import DOMAINS
    from afa.sim.scenes import _frames

    cfg = EnvConfig("drawer-open-v3", image_size=40, shadows=False)
    frames = _frames(cfg, DOMAINS, 1, seed=3)
    assert [t.split()[0].rstrip(":") for t, *_ in frames] == ["in-domain", "lighting", "texture", "distractors",
                                                              "camera", "combined"]  # fmt: skip
    evaluation = SlotScheduler([], [], seed=3, task=cfg.task, max_steps=1, keep_frames=False, timings={})
    assert evaluation.layout_index(0) != 0  # seed 3's rollout 0 meets another layout than seed 0's
    with VisuomotorEnv(cfg) as env:
        for (_, image, _, dmask), d in zip(frames, DOMAINS):
            env.apply_scene(evaluation.scene(d, 0))  # as evaluation does: scene, then reset
            np.testing.assert_array_equal(env.reset("eval", evaluation.layout_index(0)).image, image)
            env.restore_scene()
            assert dmask.any() == (d in ("distractors", "combined")), d
        env.apply_scene(evaluation.scene("id", 0))
        assert not np.array_equal(env.reset("eval", 0).image, frames[0][1])  # the old, wrong layout differs


def test_light_sweep_shows_position_changes():
    from afa.sim.scenes import light_position_sweep

    sweep = light_position_sweep(EnvConfig("box-close-v3", image_size=48, shadows=False))

    def mad(frames):
        return np.mean([np.abs(f.astype(int) - frames[0]).mean() for f in frames[1:]])

    assert mad(sweep["spot"]) > 3 * mad(sweep["directional"]) and mad(sweep["spot"]) > 5


def test_schema_lists_every_domain():
    from pathlib import Path

    import yaml

    from afa.sim.metaworld.perturb import DOMAINS

    schema = yaml.safe_load((Path(__file__).parents[2] / "workflow/schemas/config.schema.yaml").read_text())
    enum = schema["properties"]["evaluate"]["properties"]["domains"]["items"]["enum"]
    assert enum == list(DOMAINS)


def test_texture_contact_sheet(tmp_path):
    from PIL import Image

    out = tmp_path / "textures.png"
    texture_contact_sheet(out, size=32)
    img = np.asarray(Image.open(out))
    assert img.shape[0] > 300 and img.shape[1] > 300


def test_overlay_mask_colours_by_label():
    image = np.zeros((2, 3, 3), np.uint8)
    mask = np.array([[0, 1, 2], [2, 1, 0]], np.uint8)
    out = overlay_mask(image, mask, alpha=1.0)
    np.testing.assert_array_equal(out, MASK_COLOURS[mask])
    dis = np.array([[True, False, False], [False, False, False]])
    np.testing.assert_array_equal(overlay_mask(image, mask, alpha=1.0, distractors=dis)[0, 0], DISTRACTOR_COLOUR)
