"""SAM2 prompts from simulator masks, the SAM2 plumbing with random weights, and the SAM2-vs-simulator IoU
table of the masks stage."""

import h5py
import numpy as np
import pandas as pd
import pytest

from afa.analysis.masks import make_masks, sam2_iou
from afa.analysis.sam2 import SAM2_CHECKPOINT, Sam2Segmenter, mask_iou, prompts_from_sim_mask
from afa.io.masks import load_masks, write_masks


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


def _frames_file(path, sim_masks, task="drawer-open-v3"):
    """A frames file with just what the masks stage reads (images, masks, attributes)."""
    n, h, w = sim_masks.shape
    with h5py.File(path, "w") as f:
        f["images"] = np.zeros((n, h, w, 3), np.uint8)
        f["masks"] = sim_masks
        f["distractors"] = np.zeros(sim_masks.shape, bool)
        f.attrs.update(task=task, camera="corner", image_size=h)
    return path


def test_sam2_iou_table_against_hand_computation(tmp_path):
    ref = np.zeros((2, 4, 4), np.uint8)
    ref[:, 0, :2] = 1  # robot: 2 px
    ref[:, 3, 3] = 2
    pred = ref.copy()
    pred[0, 0, 2] = 1  # frame 0: robot 2 of 3 -> 2/3; frame 1 exact -> 1
    pred[1, 3, 3] = 0  # frame 1: object missed -> 0; frame 0 exact -> 1
    frames = _frames_file(tmp_path / "frames.h5", ref)
    with h5py.File(frames) as f:
        attrs = dict(f.attrs)
    masks = tmp_path / "masks" / "sam2" / "drawer-open-v3.h5"
    write_masks(masks, pred, "sam2", attrs, np.zeros(pred.shape, bool), sam2="SAM2.1 Hiera-T (test)", random_init=True)
    df = sam2_iou([frames], [masks], tmp_path / "iou.csv").set_index("label")
    assert list(pd.read_csv(tmp_path / "iou.csv").columns) == ["task", "label", "n_frames", "iou", "iou_sd", "sam2", "note"]
    assert df.loc["robot", "iou"] == pytest.approx((2 / 3 + 1) / 2)
    assert df.loc["object", "iou"] == pytest.approx((1 + 0) / 2)
    assert df.loc["foreground", "iou"] == pytest.approx((3 / 4 + 2 / 3) / 2)
    assert df.loc["robot", "iou_sd"] == pytest.approx(np.std([2 / 3, 1]))
    assert (df["n_frames"] == 2).all() and (df["task"] == "drawer-open-v3").all()
    assert (df["sam2"] == "SAM2.1 Hiera-T (test)").all() and df["note"].str.contains("random weights").all()


def test_sam2_iou_refuses_simulator_masks(tmp_path):
    ref = np.zeros((1, 8, 8), np.uint8)
    ref[0, 2:4, 2:4] = 1
    frames = _frames_file(tmp_path / "frames.h5", ref)
    sim = tmp_path / "sim.h5"
    make_masks(frames, sim, "simulator")
    ms = load_masks(sim)
    assert ms.source == "simulator" and ms.sam2 == "" and ms.note == ""
    np.testing.assert_array_equal(ms.masks, ref)
    with pytest.raises(ValueError, match="not the SAM2 masks"):
        sam2_iou([frames], [sim], tmp_path / "iou.csv")
    assert not (tmp_path / "iou.csv").exists()


def test_unknown_mask_source_is_refused(tmp_path):
    frames = _frames_file(tmp_path / "frames.h5", np.zeros((1, 8, 8), np.uint8))
    with pytest.raises(ValueError, match="simulator"):
        make_masks(frames, tmp_path / "m.h5", "grabcut")
    with pytest.raises(ValueError, match="sam2"):
        write_masks(tmp_path / "m.h5", np.zeros((1, 8, 8)), "grabcut", {}, np.zeros((1, 8, 8), bool))
    with pytest.raises(ValueError, match="differ in shape"):
        write_masks(tmp_path / "m.h5", np.zeros((1, 8, 8)), "simulator", {}, np.zeros((1, 4, 4), bool))
    assert not (tmp_path / "m.h5").exists()
