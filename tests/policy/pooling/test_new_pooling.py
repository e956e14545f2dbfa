"""A new pooling is one subclass registered under a name: it then trains and evaluates with no other change."""

from __future__ import annotations

import h5py
import numpy as np
import pandas as pd
import pytest
import torch

from afa.core.config import EvalConfig, TrainConfig
from afa.evaluation.evaluate import evaluate_policy
from afa.policy.pooling import Pooling, get_pooling, list_poolings, register_pooling
from afa.policy.train import train_policies
from afa.pvr import create_pvr
from afa.sim.metaworld import EnvConfig


class ToyMax(Pooling):
    """Channel-wise max over the local tokens, then a learned scale (the worked example of docs/design.md)."""

    label = "PVR+MAX"
    paper_order = 4

    def __init__(self, in_features: int, grid=None, scale_init: float = 1.0) -> None:
        super().__init__(in_features, grid)
        self.scale = torch.nn.Parameter(torch.full((in_features,), float(scale_init)))
        self.out_features = in_features

    def extra_kwargs(self):
        return {"scale_init": float(self.scale.detach()[0])}

    def pool(self, tokens, global_feat):
        return tokens.max(dim=-2).values * self.scale, None


def _features_for(pvr, tmp_path, image_size: int):
    """A feature cache and demos pair with the PVR's token shapes (random values, the real file layout)."""
    rng = np.random.default_rng(0)
    n, L, C = 40, pvr.num_tokens, pvr.embed_dim
    feat, demos = tmp_path / "feat.h5", tmp_path / "demos.h5"
    episode = np.repeat(np.arange(2), n // 2).astype(np.int32)
    with h5py.File(feat, "w") as f:
        f["global"] = rng.normal(size=(n, C)).astype(np.float32)
        f["tokens"] = rng.normal(size=(n, L, C)).astype(np.float16)
        f["episode"], f["step"] = episode, np.tile(np.arange(n // 2), 2).astype(np.int32)
        f.attrs.update(pvr=pvr.name, label=pvr.label, random_init=True, embed_dim=C, grid=np.array(pvr.grid),
                       num_prefix_tokens=1, num_heads=pvr.num_heads, weights_sha256="", preprocessing="{}",
                       task="button-press-wall-v3", camera="corner", image_size=image_size)  # fmt: skip
    with h5py.File(demos, "w") as d:
        d["proprio"] = rng.normal(size=(n, 4)).astype(np.float32)
        d["actions"] = np.tanh(rng.normal(size=(n, 4))).astype(np.float32)
        d["episode"] = episode
        d.attrs["task"] = "button-press-wall-v3"
    return feat, demos


@pytest.fixture()
def toymax():
    """ToyMax registered as "toymax" for one test, then removed (the registry is process-wide)."""
    from afa.policy.pooling import base

    register_pooling("toymax")(ToyMax)
    yield ToyMax
    del base._REGISTRY["toymax"]


def test_a_registered_pooling_trains_and_evaluates(tmp_path, toymax):
    assert "toymax" in list_poolings() and get_pooling("toymax").attention_source == "none"
    torch.manual_seed(0)
    pvr = create_pvr("random_vit_t16")
    env = EnvConfig("button-press-wall-v3", image_size=64, shadows=False)
    feat, demos = _features_for(pvr, tmp_path, env.image_size)
    cfg = TrainConfig(steps=4, batch_size=8, warmup_steps=0, eval_every=2, hidden=(16, 16, 16), device="cpu")
    out = tmp_path / "toymax" / "seed0"
    train_policies(feat, demos, "toymax", [0], cfg, [out], pooling_params={"scale_init": 0.5}, progress=False)
    rows = evaluate_policy(out / "policy.pt", pvr, env, EvalConfig(domains=("id",), n_rollouts=1, max_steps=3,
                           n_envs=1, device="cpu"), tmp_path / "rollouts.csv", tmp_path / "frames.png", progress=False)  # fmt: skip
    df = pd.read_csv(tmp_path / "rollouts.csv", keep_default_na=False)
    assert len(rows) == 1 and list(df["pooling"]) == ["toymax"] and list(df["steps"]) == [3]

    from afa.report.tables import pooling_label

    assert pooling_label("toymax") == "PVR+MAX"
