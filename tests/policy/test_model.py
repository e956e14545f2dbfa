"""Policy: MLP shape, truncated-Gaussian actions, attention pass-through, checkpoint round trip."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.stats import truncnorm

from afa.policy.model import Policy, check_features_match, load_policy, save_policy, truncated_normal
from afa.policy.pooling import create_pooling, list_poolings

C, GRID = 16, (2, 3)
L = GRID[0] * GRID[1]


def _inputs(b=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, L, C, generator=g).half(), torch.randn(b, C, generator=g), torch.randn(b, 4, generator=g)


def _policy(name: str, **kw) -> Policy:
    extra = {"afa": {"head_dim": 8}, "ss": {"keypoints": 3}, "tl": {"num_tokens": 2}}.get(name, {})
    return Policy(create_pooling(name, C, GRID, **extra), hidden=(32, 32, 32), **kw)


def test_mlp_is_four_linear_layers_with_relu_and_tanh_output():
    p = _policy("global")
    linears = [m for m in p.mlp if isinstance(m, torch.nn.Linear)]
    assert len(linears) == 4 and sum(isinstance(m, torch.nn.ReLU) for m in p.mlp) == 3
    assert linears[0].in_features == C + 4 and linears[-1].out_features == 4
    with torch.no_grad():
        linears[-1].bias.fill_(100.0)
    mean = p(*_inputs())
    assert mean.shape == (5, 4) and torch.all(mean <= 1) and torch.all(mean > 0.99)


def test_proprio_is_normalised_with_stored_stats():
    p = _policy("global")
    tok, glob, prop = _inputs()
    p.set_proprio_stats(torch.tensor([1.0, 2.0, 3.0, 4.0]), torch.tensor([2.0, 2.0, 2.0, 0.0]))
    assert p.proprio_std[3] == pytest.approx(1e-6)
    ref = torch.tanh(p.mlp(torch.cat([glob, (prop - p.proprio_mean) / p.proprio_std], -1)))
    torch.testing.assert_close(p(tok, glob, prop), ref)


@pytest.mark.parametrize("mu", [0.0, 0.5, 0.95, -1.0, 1.3])
def test_truncated_normal_in_bounds_and_mean(mu):
    std, n = 0.3, 200_000
    x = truncated_normal(torch.full((n,), mu), std, generator=torch.Generator().manual_seed(0))
    assert torch.all(x >= -1) and torch.all(x <= 1)
    a, b = (-1 - mu) / std, (1 - mu) / std
    ref_mean, ref_std = truncnorm.mean(a, b, loc=mu, scale=std), truncnorm.std(a, b, loc=mu, scale=std)
    assert float(x.double().mean()) == pytest.approx(ref_mean, abs=4 * ref_std / np.sqrt(n))
    assert float(x.double().std()) == pytest.approx(ref_std, rel=0.02)


@pytest.mark.parametrize("std", [0.01, 0.1, 0.5, 2.0])
@pytest.mark.parametrize("mu", [-5.0, -4.0, -3.0, -2.0, -1.5, -1.0, 0.0, 0.7, 1.0, 2.0, 3.0, 5.0])
def test_truncated_normal_matches_scipy_for_any_mean(mu, std):
    """KS test and moments against scipy.stats.truncnorm, also for means many std outside [-1, 1]
    (mu = -5, std = 0.1: the interval starts 40 std above the mean, where plain ndtr rounds to 1)."""
    from scipy.stats import kstest

    n = 20_000
    seed = int(1000 * (mu + 10) + 100 * std)
    x = truncated_normal(torch.full((n,), mu, dtype=torch.float64), std, generator=torch.Generator().manual_seed(seed))
    assert x.dtype == torch.float64 and torch.all(x >= -1) and torch.all(x <= 1)
    ref = truncnorm((-1 - mu) / std, (1 - mu) / std, loc=mu, scale=std)
    assert kstest(x.numpy(), ref.cdf).pvalue > 1e-4
    ref_mean, ref_std = _truncnorm_moments(mu, std, -1.0, 1.0)
    assert float(x.mean()) == pytest.approx(ref_mean, abs=5 * ref_std / np.sqrt(n))
    assert float(x.std()) == pytest.approx(ref_std, rel=0.05)


def _truncnorm_moments(mu, std, low, high):
    """Mean and std of the truncated normal in 50-digit arithmetic (scipy's std loses digits far in a tail)."""
    import mpmath as mp

    with mp.workdps(50):
        a, b = mp.mpf(low - mu) / std, mp.mpf(high - mu) / std
        z = mp.ncdf(-a) - mp.ncdf(-b) if a > 0 else mp.ncdf(b) - mp.ncdf(a)  # no 1 - 1 in the upper tail
        pa, pb = mp.npdf(a), mp.npdf(b)
        m1 = (pa - pb) / z
        var = 1 + (a * pa - b * pb) / z - m1**2
        return float(mu + std * m1), float(std * mp.sqrt(var))


def test_truncated_normal_is_deterministic_per_generator_and_keeps_dtype():
    mean = torch.linspace(-5, 5, 101)
    a = truncated_normal(mean, 0.1, generator=torch.Generator().manual_seed(7))
    b = truncated_normal(mean, 0.1, generator=torch.Generator().manual_seed(7))
    c = truncated_normal(mean, 0.1, generator=torch.Generator().manual_seed(8))
    assert torch.equal(a, b) and not torch.equal(a, c) and a.dtype == torch.float32
    # far outside the interval the samples hug the nearer bound, but are not all equal to it
    assert torch.all(a[:10] < -0.9) and torch.all(a[-10:] > 0.9) and len(set(a[:10].tolist())) > 1
    with pytest.raises(ValueError, match="std must be > 0"):
        truncated_normal(mean, 0.0)


def test_act_sampling_and_deterministic():
    p = _policy("afa", action_std=0.2)
    tok, glob, prop = _inputs()
    mean = p(tok, glob, prop)
    assert torch.equal(p.act(tok, glob, prop, deterministic=True), mean)
    a1 = p.act(tok, glob, prop, generator=torch.Generator().manual_seed(3))
    a2 = p.act(tok, glob, prop, generator=torch.Generator().manual_seed(3))
    assert torch.equal(a1, a2) and not torch.equal(a1, mean)
    assert torch.all(a1.abs() <= 1) and a1.shape == (5, 4)


def test_forward_returns_pooling_attention():
    tok, glob, prop = _inputs()
    mean, attn = _policy("afa")(tok, glob, prop, return_attention=True)
    assert attn.shape == (5, C // 8, L) and mean.shape == (5, 4)
    torch.testing.assert_close(attn.sum(-1), torch.ones(5, C // 8))
    for name in ("global", "ss", "tl"):
        assert _policy(name)(tok, glob, prop, return_attention=True)[1] is None


@pytest.mark.parametrize("name", list_poolings())
def test_save_load_round_trip(tmp_path, name):
    p = _policy(name, action_std=0.05)
    p.set_proprio_stats(torch.arange(4.0), torch.full((4,), 0.5))
    cfg = {"pvr": "synthetic", "task": "drawer-open-v3", "seed": 4, "features_attrs": {"embed_dim": C, "grid": np.array(GRID)}}
    save_policy(tmp_path / "policy.pt", p, cfg)
    ckpt = torch.load(tmp_path / "policy.pt", weights_only=True)
    assert set(ckpt) == {"state_dict", "config"}
    q, config = load_policy(tmp_path / "policy.pt")
    assert config["pooling"] == name and config["seed"] == 4 and config["grid"] == list(GRID)
    assert config["features_attrs"]["grid"] == list(GRID) and config["action_std"] == 0.05
    assert config["proprio_mean"] == [0.0, 1.0, 2.0, 3.0]
    assert type(q.pooling) is type(p.pooling) and q.pooling.out_features == p.pooling.out_features
    sa, sb = p.state_dict(), q.state_dict()
    assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    tok, glob, prop = _inputs()
    assert torch.equal(p(tok, glob, prop), q(tok, glob, prop))
    assert not q.training


def test_save_refuses_non_plain_config(tmp_path):
    with pytest.raises(TypeError, match="plain"):
        save_policy(tmp_path / "p.pt", _policy("global"), {"pvr": object()})
    assert not list(tmp_path.iterdir())


def test_check_features_match():
    cfg = {"pvr": "dinov2_b14", "in_features": 768, "grid": [16, 16], "features_attrs": {"random_init": False}}
    check_features_match(cfg, "dinov2_b14", 768, (16, 16), random_init=False)
    with pytest.raises(ValueError, match="pvr.*embed_dim"):
        check_features_match(cfg, "mae_b16", 1024, (16, 16))
    with pytest.raises(ValueError, match="random_init"):
        check_features_match(cfg, "dinov2_b14", 768, (16, 16), random_init=True)
