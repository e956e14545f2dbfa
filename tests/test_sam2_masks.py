"""SAM2 prompts from simulator masks, and the SAM2 plumbing with random weights."""

import numpy as np
import pytest

from afa.sam2_masks import SAM2_CHECKPOINT, Sam2Segmenter, mask_iou, prompts_from_sim_mask


def _scene_mask() -> np.ndarray:
    """A 64x64 label mask with a concave robot (an L) and two objects, one of them a ring."""
    m = np.zeros((64, 64), np.uint8)
    m[2:40, 4:10] = 1  # L: vertical bar
    m[34:40, 4:30] = 1  # L: horizontal bar
    yy, xx = np.mgrid[:64, :64]
    r = np.hypot(yy - 20, xx - 45)
    m[(r >= 6) & (r <= 10)] = 2  # ring: its centre is NOT inside it
    m[50:60, 40:55] = 2  # a box
    return m


def test_prompt_points_lie_inside_their_masks():
    m = _scene_mask()
    prompts = prompts_from_sim_mask(m)
    assert sorted({p.label for p in prompts}) == [1, 2]
    assert sum(p.label == 2 for p in prompts) == 2  # one prompt per object component
    for p in prompts:
        for x, y in p.points:
            assert m[int(y), int(x)] == p.label, (p.label, x, y)
        x0, y0, x1, y1 = p.box
        comp = m == p.label
        # the box contains the point and lies inside the image
        assert x0 <= p.points[0, 0] < x1 and y0 <= p.points[0, 1] < y1
        assert 0 <= x0 < x1 <= 64 and 0 <= y0 < y1 <= 64
        assert comp[int(y0) : int(y1), int(x0) : int(x1)].sum() >= p.area


def test_prompt_boxes_are_tight():
    m = np.zeros((32, 32), np.uint8)
    m[3:9, 10:21] = 2
    (p,) = prompts_from_sim_mask(m)
    np.testing.assert_array_equal(p.box, [10, 3, 21, 9])


def test_prompts_skip_absent_labels_and_specks():
    m = np.zeros((16, 16), np.uint8)
    m[0, 0] = 2  # 1 pixel: below min_area
    assert prompts_from_sim_mask(m) == []


def test_mask_iou_known_case():
    ref = np.zeros((4, 4), np.uint8)
    pred = np.zeros((4, 4), np.uint8)
    ref[0, :2] = 1  # robot: 2 px
    pred[0, 1:3] = 1  # 1 shared of 3 -> 1/3
    ref[3, 3] = pred[3, 3] = 2
    out = mask_iou(pred, ref)
    assert out["robot"] == pytest.approx(1 / 3)
    assert out["object"] == 1.0
    assert out["foreground"] == pytest.approx(2 / 4)


def test_missing_checkpoint_names_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"sam2\.1_hiera_tiny\.pt"):
        Sam2Segmenter(checkpoint=tmp_path / "nope.pt")
    with pytest.raises(FileNotFoundError, match="dl.fbaipublicfiles.com"):
        Sam2Segmenter(checkpoint=tmp_path / SAM2_CHECKPOINT)


@pytest.mark.slow
def test_random_init_sam2_gives_label_masks_of_the_image_shape():
    pytest.importorskip("sam2")
    seg = Sam2Segmenter(random_init=True)
    assert seg.random_init and "random-init" in seg.source
    m = _scene_mask()
    img = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    out = seg.segment(img[None], [prompts_from_sim_mask(m)])
    assert out.shape == (1, 64, 64) and out.dtype == np.uint8
    assert set(np.unique(out)) <= {0, 1, 2}
