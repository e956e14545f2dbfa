"""Several camera views side by side (afa.pvr.views): each view encoded on its own, the token grids joined.

The reference is the bare PVR run on each view alone and the joined grid assembled position by position.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import torch

from afa.pvr import SideBySide, create_pvr, with_views

H, W = 32, 40  # one view; the PVRs resize to their own input


@pytest.fixture(scope="module")
def vit():
    return create_pvr("random_vit_t16")


def _frames(n: int, views: int, seed: int = 0) -> torch.Tensor:
    g = np.random.default_rng(seed)
    return torch.from_numpy(g.integers(0, 256, (n, H, views * W, 3), dtype=np.uint8))


def _reference(pvr, frames: torch.Tensor, views: int):
    """Each view through the bare PVR; the joined grid built one token at a time."""
    h, w = pvr.grid
    outs = [pvr.encode(frames[:, :, v * W : (v + 1) * W].contiguous()) for v in range(views)]
    n, c = frames.shape[0], pvr.embed_dim
    tokens = torch.empty(n, h * views * w, c)
    attention = None if outs[0].attention is None else torch.empty(n, pvr.num_heads, h * views * w)
    for v, o in enumerate(outs):
        for r in range(h):
            for col in range(w):
                tokens[:, r * views * w + v * w + col] = o.tokens[:, r * w + col]
                if attention is not None:
                    attention[:, :, r * views * w + v * w + col] = o.attention[:, :, r * w + col]
    glob = torch.stack([o.global_feat for o in outs]).mean(0)
    return glob, tokens, attention


@pytest.mark.parametrize("views", [2, 3])
def test_side_by_side_equals_each_view_alone(vit, views):
    frames = _frames(3, views)
    two = with_views(vit, views)
    out = two.encode(frames)
    glob, tokens, attention = _reference(vit, frames, views)
    assert two.grid == (vit.grid[0], views * vit.grid[1]) and two.num_tokens == tokens.shape[1]
    assert torch.allclose(out.global_feat, glob, atol=1e-5)
    assert torch.allclose(out.tokens, tokens, atol=1e-5)
    assert torch.allclose(out.attention, attention, atol=1e-6)


def test_a_cnn_has_no_attention_and_the_same_layout():
    cnn = create_pvr("efficientnet_lite0", pretrained=False)
    frames = _frames(2, 2, seed=1)
    out = SideBySide(cnn, 2).encode(frames)
    glob, tokens, _ = _reference(cnn, frames, 2)
    assert out.attention is None
    assert torch.allclose(out.tokens, tokens, atol=1e-5) and torch.allclose(out.global_feat, glob, atol=1e-5)


def test_views_are_not_interchangeable(vit):
    frames = _frames(1, 2, seed=2)
    swapped = torch.cat([frames[:, :, W:], frames[:, :, :W]], dim=2)
    a, b = (SideBySide(vit, 2).encode(f) for f in (frames, swapped))
    assert torch.allclose(a.global_feat, b.global_feat, atol=1e-5)  # the mean of the views
    assert not torch.allclose(a.tokens, b.tokens, atol=1e-3)  # but each view keeps its place in the grid


def test_bad_views_and_widths_are_refused(vit):
    assert with_views(vit, 1) is vit
    for bad in (0, -1, True, 2.0):
        with pytest.raises(ValueError, match="views must be a positive integer"):
            with_views(vit, bad)
    with pytest.raises(ValueError, match="divisible by 2"):
        SideBySide(vit, 2).encode(torch.zeros(1, H, 2 * W + 1, 3, dtype=torch.uint8))
    assert SideBySide(vit, 2).preprocessing == {**vit.preprocessing, "views": 2}


def test_the_feature_cache_of_a_two_view_file(tmp_path):
    """The ``views`` attribute of a frames file makes the cache one of the joined grid, equal to SideBySide."""
    from afa.io import features as features_file
    from afa.pvr.features import extract_features

    frames = _frames(4, 2, seed=3).numpy()
    src = tmp_path / "demos.h5"
    with h5py.File(src, "w") as f:
        f["images"] = frames
        f.attrs["views"] = 2
        f.attrs["task"] = "two_views"
    out = tmp_path / "features.h5"
    extract_features("random_vit_t16", src, out, batch_size=3, progress=False)
    vit = create_pvr("random_vit_t16")
    ref = SideBySide(vit, 2).encode(torch.from_numpy(frames))
    header = features_file.read_header(out)
    assert tuple(header.grid) == (vit.grid[0], 2 * vit.grid[1])
    with h5py.File(out, "r") as f:
        assert np.allclose(f["global"][:], ref.global_feat.numpy(), atol=1e-5)
        assert np.allclose(f["tokens"][:].astype(np.float32), ref.tokens.numpy(), atol=2e-2)
        assert '"views": 2' in f.attrs["preprocessing"]
