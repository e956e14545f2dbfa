"""Standardised visual inputs (train.feature_norm): statistics from the training split, applied before the
pooling, kept through the checkpoint; off by default (the checkpoint is then unchanged)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from afa.core.config import TrainConfig
from afa.policy.model import load_policy, save_policy
from afa.policy.train import TrainData, fit


def _data(n=64, L=4, C=8):
    g = torch.Generator().manual_seed(0)
    tokens = (torch.randn(n, L, C, generator=g) * torch.arange(1, C + 1) + 5).half()
    return TrainData(global_feat=tokens.float().mean(1), tokens=tokens, proprio=torch.randn(n, 3, generator=g),
                     actions=torch.rand(n, 2, generator=g) * 2 - 1, episode=np.arange(n) // 8, grid=(2, 2),
                     num_tokens=L)


@pytest.mark.parametrize("pooling", ["global", "afa"])
def test_feature_stats_are_the_training_splits_and_survive_the_checkpoint(pooling, tmp_path):
    data = _data()
    cfg = TrainConfig(steps=5, batch_size=8, lr=1e-3, warmup_steps=1, hidden=(8,), eval_every=5, device="cpu",
                      feature_norm=True)
    pol = fit(data, pooling, [0], cfg, progress=False)[0].policy
    g = data.global_feat.double()
    torch.testing.assert_close(pol.feature_mean, g.mean(0).float())
    torch.testing.assert_close(pol.feature_std, g.std(0, unbiased=False).float())
    if pooling == "afa":
        t = data.tokens.double().reshape(-1, 8)
        torch.testing.assert_close(pol.token_mean, t.mean(0).float(), atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(pol.token_std, t.std(0, unbiased=False).float(), atol=1e-5, rtol=1e-5)
        want = pol.mlp(torch.cat([pol.pooling((data.tokens.float() - pol.token_mean) / pol.token_std, None),
                                  (data.proprio - pol.proprio_mean) / pol.proprio_std], -1))
    else:
        assert pol.token_std is None
        want = pol.mlp(torch.cat([(data.global_feat - pol.feature_mean) / pol.feature_std,
                                  (data.proprio - pol.proprio_mean) / pol.proprio_std], -1))
    with torch.no_grad():
        got = pol(data.tokens if pooling == "afa" else None, data.global_feat, data.proprio)
        torch.testing.assert_close(got, torch.tanh(want))
    save_policy(tmp_path / "p.pt", pol, {})
    back, cfg_back = load_policy(tmp_path / "p.pt")
    assert "feature_norm" in cfg_back
    with torch.no_grad():
        torch.testing.assert_close(back(data.tokens if pooling == "afa" else None, data.global_feat, data.proprio), got)


def test_off_by_default_leaves_the_checkpoint_as_it_was(tmp_path):
    data = _data()
    cfg = TrainConfig(steps=2, batch_size=8, lr=1e-3, warmup_steps=1, hidden=(8,), eval_every=2, device="cpu")
    pol = fit(data, "global", [0], cfg, progress=False)[0].policy
    assert pol.feature_std is None and "feature_norm" not in pol.model_config()
    assert not any("feature" in k or "token_" in k for k in pol.state_dict())
