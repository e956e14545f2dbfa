import numpy as np
import pytest

from afa.envs import EnvConfig
from afa.scenes import MASK_COLOURS, draw_scenes, overlay_mask, texture_contact_sheet

pytestmark = pytest.mark.filterwarnings("ignore:Constant")


def test_draw_scenes_writes_a_pdf(tmp_path):
    out = tmp_path / "fig_scenes.pdf"
    draw_scenes([EnvConfig("drawer-open-v3", image_size=48, shadows=False)], out, n_lighting=1, n_texture=1)
    data = out.read_bytes()
    assert data.startswith(b"%PDF") and len(data) > 5000
    assert [p.name for p in tmp_path.iterdir()] == ["fig_scenes.pdf"]  # no temporary left behind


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
