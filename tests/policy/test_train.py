"""Training stage: multi-seed == single-seed, determinism, every demo trained on, validation demos, schedule,
bad input, outputs."""

from __future__ import annotations

import csv
import math

import h5py
import numpy as np
import pytest
import torch

from afa.policy.model import load_policy
from afa.policy.pooling import list_poolings
from afa.policy.train import TrainConfig, fit, load_training_data, lr_at, train_policies

C, GRID, EPISODES, STEPS_PER_EP = 16, (3, 4), 6, 20


def write_synthetic(tmp_path, *, grid=GRID, c=C, episodes=EPISODES, steps=STEPS_PER_EP, seed=0, tokens_l=None,
                    name=""):
    """A feature cache + demos pair in the design's layout, with actions a smooth function of the inputs."""
    rng = np.random.default_rng(seed)
    n = episodes * steps
    L = tokens_l if tokens_l is not None else grid[0] * grid[1]
    tokens = rng.normal(size=(n, L, c)).astype(np.float16)
    glob = tokens.astype(np.float32).mean(1) * 3.0
    proprio = rng.normal(size=(n, 4)).astype(np.float32)
    w = rng.normal(size=(c, 4)) / math.sqrt(c)
    actions = np.tanh(glob @ w + 0.3 * proprio).astype(np.float32)
    episode = np.repeat(np.arange(episodes), steps).astype(np.int32)
    step = np.tile(np.arange(steps), episodes).astype(np.int32)
    feat, demos = tmp_path / f"feat{name}.h5", tmp_path / f"demos{name}.h5"
    with h5py.File(feat, "w") as f:
        f["global"], f["tokens"], f["episode"], f["step"] = glob, tokens, episode, step
        f.attrs.update(pvr="synthetic", label="Synthetic", random_init=True, embed_dim=c, grid=np.array(grid),
                       num_prefix_tokens=1, weights_sha256="", preprocessing="{}")
    with h5py.File(demos, "w") as d:
        d["proprio"], d["actions"], d["episode"], d["step"] = proprio, actions, episode, step
        d.attrs["task"] = "button-press-wall-v3"
    return feat, demos


def small_cfg(**kw) -> TrainConfig:
    base = dict(steps=30, batch_size=16, lr=3e-3, warmup_steps=5, hidden=(32, 32, 32), eval_every=10, device="cpu")
    base.update(kw)
    return TrainConfig(**base)


#: Small pooling hyper-parameters (the config's pooling_params).
PARAMS = {"global": {}, "ss": {"keypoints": 4}, "tl": {"num_tokens": 2}, "afa": {"head_dim": 8}}


@pytest.mark.parametrize("pooling", ["global", "ss", "tl", "afa"])
def test_multi_seed_matches_single_seed(tmp_path, pooling):
    feat, demos = write_synthetic(tmp_path)
    data = load_training_data(feat, demos)
    val = load_training_data(*write_synthetic(tmp_path, episodes=2, seed=1, name="-val"))
    cfg = small_cfg()
    together = fit(data, pooling, [3, 7, 11], cfg, PARAMS[pooling], stacked=True, progress=False, val_data=val)
    alone = fit(data, pooling, [7], cfg, PARAMS[pooling], stacked=False, progress=False, val_data=val)[0]
    a, b = together[1].policy.state_dict(), alone.policy.state_dict()
    # Batched (vmapped) kernels may sum in another order than the unbatched ones: on one machine
    # global/ss/afa came out bit-identical and tl (its conv is batched as a grouped conv) within 2e-7 after
    # 30 Adam steps; the tolerance leaves room for other BLAS builds and thread counts.
    # Spatial Softmax's projection bias adds a constant to each keypoint map, which its softmax over the
    # locations removes: its gradient is zero up to rounding, and Adam (which divides by the gradient's
    # size, floored at eps) turns that rounding into steps of ~lr * 1e-2. Its value is arbitrary and its
    # effect on the pooled output is nil, so the output is compared instead of that parameter.
    free = {"pooling.proj.bias"} if pooling == "ss" else set()
    for k in a:
        if k not in free:
            torch.testing.assert_close(a[k], b[k], rtol=1e-5, atol=1e-6, msg=f"{pooling}: {k}")
    tokens = torch.randn(5, GRID[0] * GRID[1], C, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        pa, _ = together[1].policy.pooling.pool(tokens, tokens.mean(1))
        pb, _ = alone.policy.pooling.pool(tokens, tokens.mean(1))
    torch.testing.assert_close(pa, pb, rtol=1e-5, atol=1e-6, msg=f"{pooling}: pooled output")
    for ra, rb in zip(together[1].curve, alone.curve):
        assert ra["train_loss"] == pytest.approx(rb["train_loss"], rel=1e-5)
        assert ra["val_loss"] == pytest.approx(rb["val_loss"], rel=1e-5)
    # seeds differ from each other
    assert not torch.equal(together[0].policy.state_dict()["mlp.0.weight"], a["mlp.0.weight"])


@pytest.mark.parametrize("stacked", [False, True])
def test_same_seed_same_weights_bit_for_bit(tmp_path, stacked):
    feat, demos = write_synthetic(tmp_path)
    data = load_training_data(feat, demos)
    val = load_training_data(*write_synthetic(tmp_path, episodes=2, seed=1, name="-val"))
    cfg = small_cfg(steps=10)
    seeds = [1, 2] if stacked else [1]
    r1 = fit(data, "afa", seeds, cfg, PARAMS["afa"], stacked=stacked, progress=False, val_data=val)
    r2 = fit(data, "afa", seeds, cfg, PARAMS["afa"], stacked=stacked, progress=False, val_data=val)
    for x, y in zip(r1, r2):
        sa, sb = x.policy.state_dict(), y.policy.state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa)
        assert x.curve == y.curve


@pytest.mark.parametrize("pooling", ["tl", "afa"])
def test_tokens_cast_once_or_per_batch_train_the_same_bits(tmp_path, monkeypatch, pooling):
    """Casting the float16 tokens to float32 up front (small caches) is a speed-up only: the weights and the
    curve equal those of the per-batch cast (large caches) bit for bit."""
    import afa.policy.train as train_mod

    data = load_training_data(*write_synthetic(tmp_path))
    val = load_training_data(*write_synthetic(tmp_path, episodes=2, seed=1, name="-val"))
    cfg = small_cfg(steps=12)
    once = fit(data, pooling, [4], cfg, PARAMS[pooling], stacked=False, progress=False, val_data=val)[0]
    assert data.tokens.dtype == torch.float16  # the loaded data itself is left as it was
    monkeypatch.setattr(train_mod, "PRECAST_TOKENS_BYTES", 0)
    per_batch = fit(data, pooling, [4], cfg, PARAMS[pooling], stacked=False, progress=False, val_data=val)[0]
    sa, sb = once.policy.state_dict(), per_batch.policy.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert once.curve == per_batch.curve


def test_inputs_cast_tokens_once_only_below_the_budget(monkeypatch):
    import afa.policy.train as train_mod

    data = train_mod.TrainData(global_feat=torch.zeros(3, C), tokens=torch.ones(3, 12, C, dtype=torch.float16),
                               proprio=torch.zeros(3, 4), actions=torch.zeros(3, 4), episode=np.zeros(3, int))
    policy = train_mod.build_policy(0, "afa", C, GRID, PARAMS["afa"], small_cfg())
    assert train_mod._Inputs(data, True, torch.device("cpu"), policy).tokens.dtype == torch.float32
    monkeypatch.setattr(train_mod, "PRECAST_TOKENS_BYTES", 3 * 12 * C * 4 - 1)
    inputs = train_mod._Inputs(data, True, torch.device("cpu"), policy)
    assert inputs.tokens.dtype == torch.float16
    assert inputs.gather(torch.tensor([0, 2]))[0].dtype == torch.float32


def test_overfits_tiny_dataset(tmp_path):
    feat, demos = write_synthetic(tmp_path, episodes=2, steps=16)
    data = load_training_data(feat, demos)
    cfg = small_cfg(steps=300, batch_size=32, lr=3e-3, warmup_steps=10, eval_every=50,
                    hidden=(64, 64, 64))
    res = fit(data, "global", [0], cfg, progress=False)[0]
    first, last = res.curve[0]["train_loss"], res.curve[-1]["train_loss"]
    with torch.no_grad():
        pred = res.policy(None, data.global_feat, data.proprio)
    mse = float(((pred - data.actions) ** 2).mean())
    var = float(data.actions.var())
    assert last < first / 5 and mse < 0.05 * var, (first, last, mse, var)


def test_train_policies_writes_outputs(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    cfg = small_cfg(steps=20)
    outs = [tmp_path / "out" / f"seed{s}" for s in (0, 1)]
    vfeat, vdemos = write_synthetic(tmp_path, episodes=2, seed=1, name="-val")
    configs = train_policies(feat, demos, "ss", [0, 1], cfg, outs, pooling_params=PARAMS["ss"], progress=False,
                             val_features_path=vfeat, val_demos_path=vdemos)
    for s, out, cfg_s in zip((0, 1), outs, configs):
        assert {p.name for p in out.iterdir()} == {"policy.pt", "train_curve.csv", "train_curve.png"}
        policy, config = load_policy(out / "policy.pt")
        for key in ("pvr", "pooling", "task", "seed", "pooling_kwargs", "in_features", "grid", "hidden",
                    "action_std", "proprio_mean", "proprio_std", "features_attrs"):
            assert key in config, key
        assert config["seed"] == s and config["pvr"] == "synthetic" and config["task"] == "button-press-wall-v3"
        assert config["grid"] == list(GRID) and config["pooling_kwargs"]["keypoints"] == 4
        assert config["features_attrs"]["embed_dim"] == C
        assert cfg_s["seed"] == s
        rows = list(csv.DictReader(open(out / "train_curve.csv")))
        assert [int(r["step"]) for r in rows] == [10, 20]
        assert all(math.isfinite(float(r["val_loss"])) for r in rows)
    assert not list((tmp_path / "out").rglob(".*tmp*"))


def test_training_uses_every_demo_episode(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    data = load_training_data(feat, demos)
    outs = [tmp_path / "out"]
    [config] = train_policies(feat, demos, "global", [0], small_cfg(steps=4, warmup_steps=0, eval_every=2), outs,
                                progress=False)
    assert config["train_frames"] == EPISODES * STEPS_PER_EP and config["train_episodes"] == EPISODES
    assert config["val_frames"] == 0 and config["val_episodes"] == 0
    # the proprioception statistics come from every episode, none held out
    _, ck = load_policy(outs[0] / "policy.pt")
    np.testing.assert_allclose(ck["proprio_mean"], data.proprio.mean(0).numpy(), rtol=1e-5, atol=1e-6)
    # no validation demos: no validation loss
    rows = list(csv.DictReader(open(outs[0] / "train_curve.csv")))
    assert rows and all(math.isnan(float(r["val_loss"])) for r in rows)


def test_validation_demos_change_no_weight(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    data = load_training_data(feat, demos)
    val = load_training_data(*write_synthetic(tmp_path, episodes=2, seed=1, name="-val"))
    cfg = small_cfg(steps=12, eval_every=4)
    [a] = fit(data, "afa", [0], cfg, PARAMS["afa"], stacked=False, progress=False)
    [b] = fit(data, "afa", [0], cfg, PARAMS["afa"], stacked=False, progress=False, val_data=val)
    sa, sb = a.policy.state_dict(), b.policy.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert [r["train_loss"] for r in a.curve] == [r["train_loss"] for r in b.curve]
    # the validation loss is the policy's mean action MSE on the validation frames
    with torch.no_grad():
        pred = b.policy(val.tokens.float(), val.global_feat, val.proprio)
    assert b.curve[-1]["val_loss"] == pytest.approx(float(((pred - val.actions) ** 2).mean()), rel=1e-4)


def test_validation_features_of_another_pvr_are_refused(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    vfeat, vdemos = write_synthetic(tmp_path, episodes=2, seed=1, c=C + 4, name="-val")
    with pytest.raises(ValueError, match="validation features"):
        train_policies(feat, demos, "global", [0], small_cfg(steps=2, warmup_steps=0), [tmp_path / "o"], progress=False,
                       val_features_path=vfeat, val_demos_path=vdemos)
    with pytest.raises(ValueError, match="both"):
        train_policies(feat, demos, "global", [0], small_cfg(steps=2, warmup_steps=0), [tmp_path / "o"], progress=False,
                       val_features_path=vfeat)


def _reference_lr(step, steps, warmup, lr, schedule):
    """The schedule written out: linear warm-up to lr over `warmup` steps, then cosine to 0 or constant."""
    if step < warmup:
        return lr * (step + 1) / warmup
    if schedule == "constant":
        return lr
    t = (step - warmup) / (steps - warmup)
    return lr * (1 + math.cos(math.pi * t)) / 2


@pytest.mark.parametrize("schedule", ["cosine", "constant"])
def test_lr_at_follows_the_schedule_key(schedule):
    cfg = TrainConfig(steps=200, warmup_steps=20, lr=0.5, schedule=schedule)
    for step in range(200):
        assert lr_at(step, cfg) == pytest.approx(_reference_lr(step, 200, 20, 0.5, schedule), abs=1e-12)
    if schedule == "constant":
        assert lr_at(150, cfg) == 0.5


def test_warmup_poolings_limits_the_schedule_to_those_poolings():
    cfg = TrainConfig(steps=100, warmup_steps=10, lr=1.0, warmup_poolings=["afa"])
    assert [lr_at(s, cfg, "afa") for s in (0, 55)] == pytest.approx([0.1, 0.5])
    assert [lr_at(s, cfg, "ss") for s in (0, 55, 99)] == [1.0, 1.0, 1.0]
    every = TrainConfig(steps=100, warmup_steps=10, lr=1.0)
    assert every.warmup_poolings == ("all",) and lr_at(0, every, "ss") == pytest.approx(0.1)


def test_fit_steps_at_the_pooling_s_learning_rate(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    data = load_training_data(feat, demos)
    cfg = small_cfg(steps=20, eval_every=5, warmup_steps=10, warmup_poolings=["afa"])
    [ss] = fit(data, "ss", [0], cfg, PARAMS["ss"], stacked=False, progress=False)
    [af] = fit(data, "afa", [0], cfg, PARAMS["afa"], stacked=False, progress=False)
    assert [r["lr"] for r in ss.curve] == [cfg.lr] * 4
    assert [r["lr"] for r in af.curve] == pytest.approx([_reference_lr(s - 1, 20, 10, cfg.lr, "cosine")
                                                         for s in (5, 10, 15, 20)])  # fmt: skip


def test_lr_schedule():
    cfg = TrainConfig(steps=100, warmup_steps=10, lr=1.0)
    assert lr_at(0, cfg) == pytest.approx(0.1) and lr_at(9, cfg) == pytest.approx(1.0)
    assert lr_at(10, cfg) == pytest.approx(1.0) and lr_at(55, cfg) == pytest.approx(0.5)
    assert lr_at(99, cfg) < 0.001


@pytest.mark.parametrize(
    "kw", [dict(steps=0), dict(batch_size=-1), dict(lr=0.0), dict(warmup_steps=10, steps=5), dict(schedule="linear"),
           dict(warmup_poolings=["all", "afa"]), dict(warmup_poolings=[]), dict(hidden=()), dict(action_std=0),
           dict(device="tpu"), dict(steps=20.0), dict(lr=float("nan"))]
)
def test_config_validation(kw):
    with pytest.raises(ValueError, match="TrainConfig"):
        TrainConfig(**kw)


def test_unknown_pooling_lists_known(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    with pytest.raises(ValueError) as e:
        train_policies(feat, demos, "maxpool", [0], small_cfg(), [tmp_path / "o"], progress=False)
    for name in list_poolings():
        assert name in str(e.value)


def test_ss_on_non_grid_tokens_fails_before_training(tmp_path):
    feat, demos = write_synthetic(tmp_path, tokens_l=11)  # 11 tokens, grid attr says 3 x 4
    with pytest.raises(ValueError, match="grid"):
        train_policies(feat, demos, "ss", [0], small_cfg(), [tmp_path / "o"], pooling_params=PARAMS["ss"], progress=False)
    assert not (tmp_path / "o").exists()


def test_non_finite_features_raise(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    with h5py.File(feat, "r+") as f:
        t = f["tokens"][...]
        t[5, 2, 3] = np.nan
        f["tokens"][...] = t
    with pytest.raises(ValueError, match="NaN or inf.*frame 5"):
        train_policies(feat, demos, "afa", [0], small_cfg(), [tmp_path / "o"], pooling_params=PARAMS["afa"], progress=False)
    # the global pooling never reads the tokens, so it still trains
    train_policies(feat, demos, "global", [0], small_cfg(steps=2, warmup_steps=0, eval_every=1), [tmp_path / "o"], progress=False)


def test_nan_loss_stops_with_clear_error(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    data = load_training_data(feat, demos)
    data.global_feat[40:60] = float("nan")  # past the file check: the loss guard must stop the run
    for stacked in (False, True):
        with pytest.raises(FloatingPointError, match="NaN/inf at step"):
            fit(data, "global", [0, 1], small_cfg(), stacked=stacked, progress=False)


def test_mismatched_demos_raise(tmp_path):
    feat, _ = write_synthetic(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    _, demos = write_synthetic(other, episodes=EPISODES + 1)
    with pytest.raises(ValueError, match="does not match"):
        load_training_data(feat, demos)
