"""Each pooling against a reference computed independently (explicit loops / numpy, float64)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from afa.policy.pooling import AttentiveFeatureAggregation, Pooling, afa_heads, create_pooling, list_poolings

GRID = (3, 4)
L = GRID[0] * GRID[1]


def _inputs(b=2, c=24, dtype=torch.float64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, L, c, generator=g, dtype=dtype), torch.randn(b, c, generator=g, dtype=dtype)


def test_registry_names_and_unknown():
    assert list_poolings() == ["afa", "global", "ss", "tl"]
    with pytest.raises(ValueError) as e:
        create_pooling("maxpool", 8, GRID)
    assert all(n in str(e.value) for n in list_poolings())


@pytest.mark.parametrize("name", ["ss", "tl"])
def test_grid_poolings_need_a_grid(name):
    with pytest.raises(ValueError, match="grid"):
        create_pooling(name, 8, None)
    p = create_pooling(name, 8, GRID)
    with pytest.raises(ValueError, match="grid"):
        p.check_tokens(L + 1)
    p.check_tokens(L)


@pytest.mark.parametrize("name", ["global", "ss", "tl", "afa"])
def test_out_features_match_forward(name):
    p = create_pooling(name, 24, GRID).double()
    tokens, glob = _inputs()
    out = p(tokens, glob)
    assert isinstance(p, Pooling) and out.shape == (2, p.out_features)


# -- pvr -------------------------------------------------------------------------------------------------
def test_pvr_is_identity_without_parameters():
    p = create_pooling("global", 24, None)
    tokens, glob = _inputs()
    assert torch.equal(p(tokens, glob), glob) and torch.equal(p(None, glob), glob)
    assert sum(x.numel() for x in p.parameters()) == 0 and p.uses_tokens is False


# -- Spatial Softmax -------------------------------------------------------------------------------------
def _ss_reference(fmap: np.ndarray, temperature: float) -> np.ndarray:
    """The paper's equations with explicit loops; fmap (H, W, D) -> (x1, y1, x2, y2, ...)."""
    h, w, d = fmap.shape
    xs, ys = np.linspace(-1, 1, w), np.linspace(-1, 1, h)
    out = []
    for ch in range(d):
        z = sum(math.exp(fmap[i, j, ch] / temperature) for i in range(h) for j in range(w))
        x_hat = sum(math.exp(fmap[i, j, ch] / temperature) / z * xs[j] for i in range(h) for j in range(w))
        y_hat = sum(math.exp(fmap[i, j, ch] / temperature) / z * ys[i] for i in range(h) for j in range(w))
        out += [x_hat, y_hat]
    return np.array(out)


@pytest.mark.parametrize("temperature", [1.0, 0.5])
def test_spatial_softmax_per_channel_matches_paper(temperature):
    p = create_pooling("ss", 5, GRID, keypoints=None, temperature=temperature).double()
    with torch.no_grad():  # the float32 log T of the constructor, re-set exactly in float64
        p.log_temperature.fill_(math.log(temperature))
    tokens, glob = _inputs(c=5)
    out = p(tokens, glob).detach().numpy()
    assert out.shape == (2, 10)
    for b in range(2):
        fmap = tokens[b].numpy().reshape(GRID[0], GRID[1], 5)  # row-major tokens -> (H, W, D)
        np.testing.assert_allclose(out[b], _ss_reference(fmap, temperature), rtol=1e-10, atol=1e-12)
    assert np.all(np.abs(out) <= 1)


def test_spatial_softmax_keypoints_are_a_1x1_conv_then_the_formula():
    p = create_pooling("ss", 6, GRID, keypoints=3).double()
    with torch.no_grad():
        p.log_temperature.fill_(math.log(0.7))
    tokens, glob = _inputs(c=6)
    out = p(tokens, glob).detach().numpy()
    wt, bias = p.proj.weight.detach().numpy(), p.proj.bias.detach().numpy()
    assert out.shape == (2, 6) and p.out_features == 6
    for b in range(2):
        fmap = tokens[b].numpy().reshape(GRID[0], GRID[1], 6)
        kp = np.einsum("ijc,kc->ijk", fmap, wt) + bias
        np.testing.assert_allclose(out[b], _ss_reference(kp, 0.7), rtol=1e-10, atol=1e-12)


def test_spatial_softmax_peak_location():
    p = create_pooling("ss", 1, GRID, keypoints=None).double()
    tokens = torch.zeros(1, L, 1, dtype=torch.float64)
    tokens[0, 1 * GRID[1] + 3, 0] = 50.0  # row 1 of 3 (y = 0), column 3 of 4 (x = 1)
    x, y = p(tokens, tokens[:, 0]).detach()[0].tolist()
    assert x == pytest.approx(1.0, abs=1e-9) and y == pytest.approx(0.0, abs=1e-9)


# -- TokenLearner ----------------------------------------------------------------------------------------
def _conv3x3_same(x: np.ndarray, wt: np.ndarray) -> np.ndarray:
    """x (H, W, Cin), wt (Cout, Cin, 3, 3) -> (H, W, Cout), zero padding, cross-correlation (explicit loops)."""
    h, w, _ = x.shape
    xp = np.pad(x, ((1, 1), (1, 1), (0, 0)))
    out = np.zeros((h, w, wt.shape[0]))
    for i in range(h):
        for j in range(w):
            patch = xp[i : i + 3, j : j + 3, :]  # (3, 3, Cin)
            out[i, j] = np.einsum("abc,ocab->o", patch, wt)
    return out


def _gelu(x: np.ndarray) -> np.ndarray:
    from scipy.special import erf

    return 0.5 * x * (1 + erf(x / math.sqrt(2)))


def test_token_learner_matches_formula():
    c, m = 6, 3
    p = create_pooling("tl", c, GRID, num_tokens=m, conv_layers=3).double()
    with torch.no_grad():
        p.norm.weight.uniform_(0.5, 1.5)
        p.norm.bias.uniform_(-0.2, 0.2)
    tokens, glob = _inputs(c=c)
    out = p(tokens, glob).detach().numpy()
    assert out.shape == (2, m * c)
    convs = [mod.weight.detach().numpy() for mod in p.phi if isinstance(mod, torch.nn.Conv2d)]
    gamma, beta = p.norm.weight.detach().numpy(), p.norm.bias.detach().numpy()
    for b in range(2):
        fmap = tokens[b].numpy().reshape(GRID[0], GRID[1], c)
        mu, var = fmap.mean(-1, keepdims=True), fmap.var(-1, keepdims=True)
        x = (fmap - mu) / np.sqrt(var + 1e-5) * gamma + beta
        for k, wt in enumerate(convs):
            x = _conv3x3_same(x, wt)
            if k < len(convs) - 1:
                x = _gelu(x)
        a = 1 / (1 + np.exp(-x))  # (H, W, M) sigmoid attention maps
        h, w = GRID
        ref = np.zeros((m, c))
        for mm in range(m):  # T^(m) = 1/(HW) sum_ij A_ij^(m) F_ij
            for i in range(h):
                for j in range(w):
                    ref[mm] += a[i, j, mm] * fmap[i, j]
        ref /= h * w
        np.testing.assert_allclose(out[b], ref.reshape(-1), rtol=1e-9, atol=1e-12)


def test_token_learner_projection_option():
    p = create_pooling("tl", 8, GRID, num_tokens=2, out_dim=5)
    assert p.out_features == 5 and p(*_inputs(c=8, dtype=torch.float32)).shape == (2, 5)


# -- AFA -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("c,heads,width", [(768, 12, 768), (2048, 32, 2048), (1280, 20, 1280), (192, 3, 192),
                                           (384, 6, 384), (100, 2, 128), (32, 1, 64)])
def test_afa_head_rule(c, heads, width):
    assert afa_heads(c) == heads
    p = AttentiveFeatureAggregation(c, None)
    assert p.num_heads == heads and p.head_dim == 64 and p.out_features == width


def _afa_by_hand(p: AttentiveFeatureAggregation, tokens: torch.Tensor):
    """softmax(q (F W_K)^T / sqrt(d)) F W_V per head, projecting every token (numpy, float64)."""
    f = tokens.detach().numpy()
    nh, d = p.num_heads, p.head_dim
    k = f @ p.key.weight.detach().numpy().T + p.key.bias.detach().numpy()  # (B, L, nh*d)
    v = f @ p.value.weight.detach().numpy().T + p.value.bias.detach().numpy()
    q = p.query.detach().numpy()
    b, n = f.shape[:2]
    outs, attns = np.zeros((b, nh * d)), np.zeros((b, nh, n))
    for bi in range(b):
        for h in range(nh):
            sl = slice(h * d, (h + 1) * d)
            logits = np.array([q[sl] @ k[bi, t, sl] for t in range(n)]) / math.sqrt(d)
            e = np.exp(logits - logits.max())
            a = e / e.sum()
            attns[bi, h] = a
            outs[bi, sl] = sum(a[t] * v[bi, t, sl] for t in range(n))
    return outs, attns


@pytest.mark.parametrize("c,head_dim", [(24, 8), (20, 8)])  # 20 channels: 3 heads of 8 (width 24)
def test_afa_matches_hand_written_attention(c, head_dim):
    p = create_pooling("afa", c, GRID, head_dim=head_dim, query_init_std=1.0).double()
    tokens, glob = _inputs(c=c)
    out = p(tokens, glob, return_attention=True)
    ref_out, ref_attn = _afa_by_hand(p, tokens)
    np.testing.assert_allclose(out.detach().numpy(), ref_out, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(p.last_attention.numpy(), ref_attn, rtol=1e-10, atol=1e-13)
    assert p.last_attention.shape == (2, p.num_heads, L)
    torch.testing.assert_close(p.last_attention.sum(-1), torch.ones(2, p.num_heads, dtype=torch.float64))


def test_afa_matches_scaled_dot_product_attention():
    p = create_pooling("afa", 32, GRID, head_dim=8, query_init_std=1.0).double()
    tokens, glob = _inputs(c=32)
    nh, d = p.num_heads, p.head_dim
    q = p.query.view(1, nh, 1, d).expand(2, nh, 1, d)
    k = p.key(tokens).view(2, L, nh, d).transpose(1, 2)
    v = p.value(tokens).view(2, L, nh, d).transpose(1, 2)
    ref = F.scaled_dot_product_attention(q, k, v).reshape(2, nh * d)
    torch.testing.assert_close(p(tokens, glob), ref, rtol=1e-10, atol=1e-12)


def test_afa_attention_only_when_asked_and_gradients_flow():
    p = create_pooling("afa", 16, GRID, head_dim=8)
    tokens, glob = _inputs(c=16, dtype=torch.float32)
    p(tokens, glob)
    assert p.last_attention is None
    p(tokens, glob).sum().backward()
    assert all(t.grad is not None and t.grad.abs().sum() > 0 for t in (p.query, p.key.weight, p.value.weight))
