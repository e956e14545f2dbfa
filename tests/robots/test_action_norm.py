"""Per-dimension action normalisation of the policy (real arms' joint targets), and that sim is unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from afa.policy.model import Policy, load_policy, save_policy
from afa.policy.pooling import create_pooling
from afa.policy.train import TrainConfig, TrainData, fit


def _policy(action_dim: int = 3) -> Policy:
    torch.manual_seed(0)
    return Policy(create_pooling("global", 8, None), proprio_dim=2, action_dim=action_dim, hidden=(16, 16))


def test_default_policy_has_no_action_norm_in_state_or_config():
    p = _policy()
    assert not p.has_action_norm
    assert not any(k.startswith("action_") for k in p.state_dict())
    assert "action_center" not in p.model_config() and "action_scale" not in p.model_config()
    a = torch.randn(5, 3)
    assert p.normalise_action(a) is a and p.unnormalise_action(a) is a


def test_action_range_maps_min_max_onto_unit_interval():
    p = _policy()
    low, high = torch.tensor([-200.0, 0.0, 10.0]), torch.tensor([100.0, 1.0, 10.0])  # last dim constant
    p.set_action_range(low, high)
    z = p.normalise_action(torch.stack([low, high]))
    assert torch.allclose(z[:, :2], torch.tensor([[-1.0, -1.0], [1.0, 1.0]]))
    assert torch.isfinite(z).all()
    # reference formula: a = (high + low) / 2 + (high - low) / 2 * z
    zz = torch.tensor([[0.5, -0.25, 0.0]])
    ref = (high + low) / 2 + torch.tensor([150.0, 0.5, 1.0]) * zz  # a constant dimension gets half-range 1
    assert torch.allclose(p.unnormalise_action(zz), ref)
    with pytest.raises(ValueError, match="action_dim"):
        p.set_action_norm([0.0], [1.0])


def test_act_returns_robot_units_and_checkpoint_round_trips(tmp_path):
    p = _policy()
    p.set_action_range(torch.tensor([0.0, -90.0, 5.0]), torch.tensor([100.0, 90.0, 6.0]))
    g, pr = torch.randn(4, 8), torch.randn(4, 2)
    mean = p(None, g, pr)
    assert (mean.abs() <= 1).all()
    det = p.act(None, g, pr, deterministic=True)
    assert torch.allclose(det, mean * p.action_scale + p.action_center)
    sample = p.act(None, g, pr, generator=torch.Generator().manual_seed(0))
    assert (sample[:, 0] >= 0).all() and (sample[:, 0] <= 100).all()
    save_policy(tmp_path / "policy.pt", p, {"pvr": "x"})
    q, cfg = load_policy(tmp_path / "policy.pt")
    assert q.has_action_norm and cfg["action_center"] == pytest.approx([50.0, 0.0, 5.5])
    assert torch.equal(q.act(None, g, pr, deterministic=True), det)


def _joint_data(seed: int = 0) -> TrainData:
    """Joint-space actions (degrees, far outside [-1, 1]) that are a smooth function of the features."""
    rng = np.random.default_rng(seed)
    n, c = 120, 8
    g = rng.normal(size=(n, c)).astype(np.float32)
    proprio = rng.normal(size=(n, 2)).astype(np.float32)
    w = rng.normal(size=(c, 2)) / math.sqrt(c)
    actions = np.stack([40 + 60 * np.tanh(g @ w[:, 0]), -10 + 5 * np.tanh(g @ w[:, 1])], 1).astype(np.float32)
    return TrainData(global_feat=torch.from_numpy(g), tokens=None, proprio=torch.from_numpy(proprio),
                     actions=torch.from_numpy(actions), episode=np.repeat(np.arange(6), 20))


def test_fit_with_minmax_learns_joint_targets_from_training_split_only():
    full = _joint_data()
    cfg = TrainConfig(steps=300, batch_size=32, lr=3e-3, warmup_steps=10, hidden=(64, 64), eval_every=100)
    train_idx = np.flatnonzero(full.episode < 5)
    val_idx = np.flatnonzero(full.episode == 5)

    def subset(idx, scale=1.0):
        return TrainData(global_feat=full.global_feat[idx], tokens=None, proprio=full.proprio[idx],
                         actions=full.actions[idx] * scale, episode=full.episode[idx])

    # validation actions far outside the training range: the norm must ignore them
    data, val = subset(train_idx), subset(val_idx, 3.0)
    [res] = fit(data, "global", [0], cfg, stacked=False, progress=False, action_norm="minmax", val_data=val)
    train_idx = np.arange(len(train_idx))
    a_train = data.actions[train_idx]
    assert torch.allclose(res.policy.action_center, (a_train.amax(0) + a_train.amin(0)) / 2)
    assert torch.allclose(res.policy.action_scale, (a_train.amax(0) - a_train.amin(0)) / 2)
    pred = res.policy.act(None, data.global_feat[train_idx], data.proprio[train_idx], deterministic=True)
    mse = float(((pred - a_train) ** 2).mean())
    baseline = float(((a_train - a_train.mean(0)) ** 2).mean())  # predicting the mean action
    assert mse < 0.2 * baseline
    # without the norm, the tanh cannot reach the targets at all
    [raw] = fit(data, "global", [0], cfg, stacked=False, progress=False)
    assert not raw.policy.has_action_norm
    raw_pred = raw.policy.act(None, data.global_feat[train_idx], data.proprio[train_idx], deterministic=True)
    assert float(((raw_pred - a_train) ** 2).mean()) > 10 * mse
    with pytest.raises(ValueError, match="action_norm"):
        fit(data, "global", [0], cfg, progress=False, action_norm="zscore")


def _state_data(seed: int = 0) -> TrainData:
    """Joint targets that are the joint state plus a small offset that depends on the features."""
    rng = np.random.default_rng(seed)
    n, c = 120, 8
    g = rng.normal(size=(n, c)).astype(np.float32)
    state = rng.uniform(-90, 90, size=(n, 2)).astype(np.float32)  # the joints, far apart over the workspace
    w = rng.normal(size=(c, 2)) / math.sqrt(c)
    actions = (state + 3 * np.tanh(g @ w)).astype(np.float32)  # a few degrees from where the arm is
    return TrainData(global_feat=torch.from_numpy(g), tokens=None, proprio=torch.from_numpy(state),
                     actions=torch.from_numpy(actions), episode=np.repeat(np.arange(6), 20))


def test_relative_actions_are_offsets_from_the_state_and_round_trip(tmp_path):
    p = Policy(create_pooling("global", 8, None), proprio_dim=3, action_dim=3, hidden=(16, 16))
    p.set_action_relative(True)
    p.set_action_range(torch.tensor([-5.0, -2.0, 0.0]), torch.tensor([5.0, 2.0, 1.0]))
    g, state = torch.randn(4, 8), torch.tensor([[10.0, -40.0, 3.0]]).repeat(4, 1)
    a = state + torch.tensor([1.0, -2.0, 0.5])
    # reference formula: target = (a - state - centre) / half-range
    assert torch.allclose(p.target_action(a, state), torch.tensor([[0.2, -1.0, 0.0]]).repeat(4, 1))
    det = p.act(None, g, state, deterministic=True)
    assert torch.allclose(det, state + p(None, g, state) * p.action_scale + p.action_center)
    save_policy(tmp_path / "policy.pt", p, {"pvr": "x"})
    q, cfg = load_policy(tmp_path / "policy.pt")
    assert q.action_relative and cfg["action_relative"] is True
    assert torch.equal(q.act(None, g, state, deterministic=True), det)
    assert "action_relative" not in _policy().model_config()  # absolute checkpoints are unchanged
    with pytest.raises(ValueError, match="proprio has 2 values and the actions 3"):
        _policy().set_action_relative(True)


def test_fit_relative_normalises_the_offsets_and_acts_in_joint_targets():
    data = _state_data()
    cfg = TrainConfig(steps=300, batch_size=32, lr=3e-3, warmup_steps=10, hidden=(64, 64), eval_every=100)
    [rel] = fit(data, "global", [0], cfg, stacked=False, progress=False, action_norm="relative")
    offset = data.actions - data.proprio
    assert rel.policy.action_relative
    assert torch.allclose(rel.policy.action_center, (offset.amax(0) + offset.amin(0)) / 2)
    assert torch.allclose(rel.policy.action_scale, (offset.amax(0) - offset.amin(0)) / 2)
    pred = rel.policy.act(None, data.global_feat, data.proprio, deterministic=True)
    err_rel = float(((pred - data.actions) ** 2).mean())
    assert err_rel < 0.2 * float(((offset - offset.mean(0)) ** 2).mean())  # it learned the offsets
    # absolute targets over the whole workspace, from the same steps: their error is far larger
    [ab] = fit(data, "global", [0], cfg, stacked=False, progress=False, action_norm="minmax")
    err_abs = float(((ab.policy.act(None, data.global_feat, data.proprio, deterministic=True) - data.actions) ** 2).mean())
    assert err_abs > 3 * err_rel
