"""Attention metrics against hand-computed references."""

import math

import numpy as np
import pytest

from afa.analysis.attention import attention_entropy, attention_mass, jaccard, top_mass_region
from afa.policy.attention import upsample_attention


def test_entropy_uniform_is_one_and_one_hot_is_zero():
    L = 196
    assert attention_entropy(np.full(L, 3.0)) == pytest.approx(1.0, abs=1e-12)
    one_hot = np.zeros(L)
    one_hot[17] = 1.0
    assert attention_entropy(one_hot) == pytest.approx(0.0, abs=1e-12)


def test_entropy_known_value_and_batching():
    # two equal tokens out of four: H = log 2, normalised by log 4 -> 0.5
    a = np.array([[0.5, 0.5, 0.0, 0.0], [0.25, 0.25, 0.25, 0.25]])
    np.testing.assert_allclose(attention_entropy(a), [0.5, 1.0], atol=1e-12)
    # p = (0.7, 0.2, 0.1): reference written out by hand
    p = np.array([0.7, 0.2, 0.1])
    ref = -(0.7 * math.log(0.7) + 0.2 * math.log(0.2) + 0.1 * math.log(0.1)) / math.log(3)
    assert attention_entropy(p * 5) == pytest.approx(ref, rel=1e-12)
    # (heads, h, w) with token_dims=2 equals the flattened computation
    rng = np.random.default_rng(0)
    x = rng.random((3, 4, 5))
    np.testing.assert_allclose(attention_entropy(x, token_dims=2), attention_entropy(x.reshape(3, 20)))


def test_entropy_of_empty_attention_is_nan():
    assert np.isnan(attention_entropy(np.zeros(10)))


def test_entropy_accepts_torch():
    torch = pytest.importorskip("torch")
    assert float(attention_entropy(torch.ones(2, 8))[0]) == pytest.approx(1.0)


def test_mass_of_known_map_in_known_mask():
    m = np.zeros((4, 4))
    m[0, 0], m[0, 1], m[3, 3] = 2.0, 1.0, 1.0  # total 4
    mask = np.zeros((4, 4), bool)
    mask[0, :] = True  # contains 2 + 1
    assert attention_mass(m, mask) == pytest.approx(0.75)
    assert attention_mass(m, ~mask) == pytest.approx(0.25)
    assert np.isnan(attention_mass(np.zeros((4, 4)), mask))


@pytest.mark.parametrize("mode", ["block", "bilinear"])
@pytest.mark.parametrize("size", [(64, 64), (70, 50), (112, 112)])
def test_upsampling_preserves_total_mass(mode, size):
    rng = np.random.default_rng(1)
    attn = rng.random((2, 3, 7 * 7))  # (B, heads, L)
    up = upsample_attention(attn, (7, 7), size, mode=mode)
    assert up.shape == (2, 3, *size)
    np.testing.assert_allclose(up.sum(axis=(-2, -1)), attn.sum(axis=-1), rtol=1e-10)
    assert (up >= 0).all()


def test_block_upsampling_puts_each_token_on_its_block():
    attn = np.zeros((2, 2))
    attn[0, 1] = 1.0  # top-right token
    up = upsample_attention(attn, (2, 2), 4)
    ref = np.zeros((4, 4))
    ref[0:2, 2:4] = 0.25
    np.testing.assert_array_equal(up, ref)


def test_upsampling_rejects_wrong_token_count():
    with pytest.raises(ValueError, match="grid"):
        upsample_attention(np.ones(50), (7, 7), 64)


def test_top_mass_region_known_case():
    m = np.array([[0.5, 0.3], [0.15, 0.05]])
    # 0.5 + 0.3 = 0.8 < 0.9, + 0.15 = 0.95 >= 0.9 -> three pixels
    np.testing.assert_array_equal(top_mass_region(m, 0.9), [[True, True], [True, False]])
    np.testing.assert_array_equal(top_mass_region(m, 0.5), [[True, False], [False, False]])
    # exactly reaching the threshold stops there
    np.testing.assert_array_equal(top_mass_region(m, 0.8), [[True, True], [False, False]])
    assert not top_mass_region(np.zeros((2, 2))).any()


def test_top_mass_region_uniform_map_covers_frac_of_pixels():
    region = top_mass_region(np.ones((3, 10, 10)), 0.9)
    assert region.shape == (3, 10, 10)
    np.testing.assert_array_equal(region.sum(axis=(-2, -1)), [90, 90, 90])


def test_jaccard_known_case():
    a = np.zeros((4, 4), bool)
    b = np.zeros((4, 4), bool)
    a[0:2, 0:2] = True  # 4 pixels
    b[1:3, 1:3] = True  # 4 pixels, 1 shared -> 1 / 7
    assert jaccard(a, b) == pytest.approx(1 / 7)
    assert jaccard(a, a) == 1.0
    assert jaccard(a, ~a) == 0.0
    assert np.isnan(jaccard(np.zeros((2, 2)), np.zeros((2, 2))))


def _feature_set(n=5, grid=(4, 4), c=32, attention=True, seed=0):
    from afa.io.features import FeatureSet

    rng = np.random.default_rng(seed)
    L = grid[0] * grid[1]
    attn = rng.dirichlet(np.ones(L), size=(n, 2)).astype(np.float16) if attention else None
    return FeatureSet(global_feat=rng.normal(size=(n, c)).astype(np.float32),
                      tokens=rng.normal(size=(n, L, c)).astype(np.float16), attention=attn,
                      episode=np.zeros(n, np.int32), step=np.arange(n, dtype=np.int32),
                      attrs={"pvr": "x", "grid": grid, "random_init": True})  # fmt: skip


def test_frame_attention_pvr_source_is_the_cached_cls_attention():
    from afa.policy.attention import frame_attention

    fs = _feature_set()
    out = frame_attention(fs, "pvr", None, np.zeros((5, 4), np.float32))
    assert out.dtype == np.float32 and out.shape == (5, 2, 16)
    np.testing.assert_array_equal(out, fs.attention.astype(np.float32))
    # a CNN has no cached attention; "none" never has any
    assert frame_attention(_feature_set(attention=False), "pvr", None, np.zeros((5, 4))) is None
    assert frame_attention(fs, "none", None, np.zeros((5, 4))) is None


def test_frame_attention_query_source_is_the_policy_query_on_the_cached_tokens():
    torch = pytest.importorskip("torch")
    from afa.policy.attention import frame_attention
    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling

    fs = _feature_set(n=7)
    torch.manual_seed(0)
    pol = Policy(create_pooling("afa", 32, (4, 4)), hidden=(8,)).eval()
    with torch.no_grad():
        pol.pooling.query.normal_(0, 3.0)
    proprio = np.random.default_rng(1).normal(size=(7, 4)).astype(np.float32)
    out = frame_attention(fs, "query", pol, proprio, batch_size=3)  # batches of 3, 3 and 1
    with torch.inference_mode():
        ref = pol.pooling.attention(torch.from_numpy(fs.tokens).float()).numpy()
    assert out.shape == ref.shape == (7, pol.pooling.num_heads, 16)
    np.testing.assert_allclose(out, ref, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(out.sum(-1), 1.0, atol=1e-5)
    assert np.ptp(out) > 0.05  # not a uniform map: the test would not see a wrong query
    with pytest.raises(ValueError, match="policy"):
        frame_attention(fs, "query", None, proprio)


def test_no_attention_note_names_the_cnn_case():
    from afa.policy.attention import NO_ATTENTION_NOTE

    assert "no attention" in NO_ATTENTION_NOTE and "CNN" in NO_ATTENTION_NOTE
