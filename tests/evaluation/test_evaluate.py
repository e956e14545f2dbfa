"""afa.evaluation.evaluate on the real simulator: small images, few steps, random-weight policies."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pandas as pd
import pytest
import torch

from afa.core.config import EvalConfig
from afa.evaluation.evaluate import evaluate_policy, run_rollouts
from afa.io.rollouts import COLUMNS as ROLLOUT_COLUMNS
from afa.policy.model import Policy, save_policy
from afa.policy.pooling import create_pooling
from afa.pvr import create_pvr
from afa.sim.metaworld import EnvConfig, VisuomotorEnv
from afa.sim.metaworld.perturb import sample_scene

TASK = "button-press-wall-v3"
PVR = "random_vit_t16"
ENV = EnvConfig(TASK, image_size=64, shadows=False)


@pytest.fixture(scope="module", autouse=True)
def _one_thread():
    # the evaluation job runs with the threads Snakemake gives it; tests share 2 cores with each other
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="module")
def pvr():
    torch.manual_seed(0)
    return create_pvr(PVR)


def _policy(pvr, pooling: str, seed: int = 0) -> Policy:
    torch.manual_seed(seed)
    return Policy(create_pooling(pooling, pvr.embed_dim, pvr.grid)).eval()


def _config(pvr, pooling: str, seed: int, pvr_name: str | None = None) -> dict:
    return {
        "pvr": pvr_name or pvr.name,
        "pooling": pooling,
        "task": TASK,
        "seed": seed,
        "features_attrs": {"pvr": pvr_name or pvr.name, "random_init": pvr.random_init,
                           "weights_sha256": pvr.weights_sha256, "embed_dim": pvr.embed_dim,
                           "camera": ENV.camera, "image_size": ENV.image_size},
    }  # fmt: skip


def test_eval_config_validation():
    with pytest.raises(ValueError, match="domains"):
        EvalConfig(domains=("id", "fog"))
    with pytest.raises(ValueError, match="n_envs"):
        EvalConfig(n_envs=0)
    with pytest.raises(ValueError, match="max_steps"):
        EvalConfig(max_steps=501)
    with pytest.raises(ValueError, match="max_failed_fraction"):
        EvalConfig(max_failed_fraction=1.5)
    with pytest.raises(ValueError, match="device"):
        EvalConfig(device="tpu")
    assert EvalConfig(domains=["id"]).domains == ("id",)


def test_evaluate_policy_outputs(pvr, tmp_path):
    path = tmp_path / "policy.pt"
    save_policy(path, _policy(pvr, "afa"), _config(pvr, "afa", seed=3))
    cfg = EvalConfig(n_rollouts=1, max_steps=6, n_envs=2, device="cpu")
    out_csv, out_png = tmp_path / "rollouts.csv", tmp_path / "frames.png"
    evaluate_policy(path, pvr, ENV, cfg, out_csv, out_png, progress=False)
    df = pd.read_csv(out_csv, keep_default_na=False)
    assert list(df.columns) == list(ROLLOUT_COLUMNS)
    assert list(df.domain) == ["id", "lighting", "texture"]
    assert (df.pvr == PVR).all() and (df.pooling == "afa").all() and (df.seed == 3).all()
    assert (df.task == TASK).all() and (df.random_init == 1).all()
    assert (df.steps == 6).all() and (df.error == "").all()
    for _, r in df.iterrows():  # the scene is that (domain, task, seed, rollout)'s, whatever the policy
        want = sample_scene(r.domain, TASK, int(r.seed), int(r.rollout)).to_dict()
        assert json.loads(r.scene) == json.loads(json.dumps(want))
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*tmp*"))  # atomic writes leave no temporary files


def test_deterministic_and_independent_of_n_envs(pvr):
    policy = _policy(pvr, "afa")
    # 4 rollouts on 1 env vs 3 envs (one env runs two rollouts in a row)
    cfg1 = EvalConfig(domains=("id", "lighting"), n_rollouts=2, max_steps=6, n_envs=1)
    cfg3 = EvalConfig(domains=("id", "lighting"), n_rollouts=2, max_steps=6, n_envs=3)
    a = run_rollouts(policy, pvr, ENV, cfg1, seed=5, progress=False)
    b = run_rollouts(policy, pvr, ENV, cfg3, seed=5, progress=False)
    c = run_rollouts(policy, pvr, ENV, cfg3, seed=5, progress=False)
    assert [(r.domain, r.rollout) for r in a] == [(r.domain, r.rollout) for r in b]
    assert [(r.success, r.steps) for r in a] == [(r.success, r.steps) for r in b]
    for ra, rb, rc in zip(a, b, c):
        np.testing.assert_array_equal(rb.final_proprio, rc.final_proprio)  # same run twice: identical
        np.testing.assert_array_equal(ra.final_proprio, rb.final_proprio)  # per-slot forwards on the CPU
    # the sampled actions move the hand: different seeds give different trajectories
    d = run_rollouts(policy, pvr, ENV, cfg1, seed=6, progress=False)
    assert any(not np.allclose(rb.final_proprio, rd.final_proprio, atol=1e-4) for rb, rd in zip(b, d))


def test_same_scenes_for_every_policy(pvr):
    cfg = EvalConfig(n_rollouts=1, max_steps=1, n_envs=3)
    a = run_rollouts(_policy(pvr, "afa"), pvr, ENV, cfg, seed=0, progress=False)
    # another pooling and another initialisation, trained with the same seed: paired with the first
    b = run_rollouts(_policy(pvr, "global", seed=1), pvr, ENV, cfg, seed=0, progress=False)
    for ra, rb in zip(a, b):
        assert ra.scene == rb.scene
        np.testing.assert_array_equal(ra.frames[0][1], rb.frames[0][1])  # first frame: same layout and scene
    assert not np.array_equal(a[0].frames[0][1], a[2].frames[0][1])  # the texture scene looks different
    c = run_rollouts(_policy(pvr, "afa"), pvr, ENV, cfg, seed=1, progress=False)  # another seed's scenes
    assert [r.scene for r in c[1:]] != [r.scene for r in a[1:]]


def test_mismatched_policy_is_refused(pvr, tmp_path):
    path = tmp_path / "policy.pt"
    save_policy(path, _policy(pvr, "afa"), _config(pvr, "afa", seed=0, pvr_name="efficientnet_lite0"))
    with pytest.raises(ValueError, match=rf"rule `train`.*--force {path}"):
        evaluate_policy(path, pvr, ENV, EvalConfig(n_rollouts=1, max_steps=2), tmp_path / "r.csv", tmp_path / "f.png")
    with pytest.raises(FileNotFoundError, match="rule `train`"):
        evaluate_policy(tmp_path / "nope.pt", pvr, ENV, EvalConfig(), tmp_path / "r.csv", tmp_path / "f.png")
    assert not (tmp_path / "r.csv").exists()


class _FaultyEnv(VisuomotorEnv):
    """The real env, with a simulator fault injected in the second step of every odd rollout."""

    def step(self, action):
        if self.index % 2 == 1 and self.steps == 1:
            raise mujoco.FatalError("mj_stackAlloc: insufficient memory (injected)")
        return super().step(action)


def test_simulator_faults_are_recorded_and_bounded(pvr, tmp_path):
    path = tmp_path / "policy.pt"
    save_policy(path, _policy(pvr, "ss"), _config(pvr, "ss", seed=1))
    out_csv = tmp_path / "rollouts.csv"
    cfg = EvalConfig(domains=("id",), n_rollouts=4, max_steps=4, n_envs=2, max_failed_fraction=0.5)
    evaluate_policy(path, pvr, ENV, cfg, out_csv, tmp_path / "f.png", progress=False, env_factory=_FaultyEnv)
    df = pd.read_csv(out_csv, keep_default_na=False)
    assert list(df.success) == [0, 0, 0, 0]
    assert list(df.steps) == [4, 2, 4, 2]
    assert df.error[1].startswith("FatalError: mj_stackAlloc") and df.error[0] == ""
    out_csv.unlink()
    strict = EvalConfig(domains=("id",), n_rollouts=4, max_steps=4, n_envs=2, max_failed_fraction=0.25)
    with pytest.raises(RuntimeError, match="2 of 4 rollouts raised"):
        evaluate_policy(path, pvr, ENV, strict, out_csv, tmp_path / "f.png", progress=False, env_factory=_FaultyEnv)
    assert not out_csv.exists()


def test_policy_from_other_image_size_is_refused(pvr, tmp_path):
    # the camera and image size come from the feature cache recorded in the checkpoint (no demos file needed)
    cfg = _config(pvr, "global", seed=2)
    cfg["features_attrs"]["image_size"] = 224
    path = tmp_path / "policy.pt"
    save_policy(path, _policy(pvr, "global"), cfg)
    with pytest.raises(ValueError, match="image_size=224.*uses 64"):
        evaluate_policy(path, pvr, ENV, EvalConfig(n_rollouts=1, max_steps=2), tmp_path / "r.csv", tmp_path / "f.png")
    cfg["features_attrs"].pop("image_size")  # a checkpoint that does not say: refused, never silently skipped
    save_policy(path, _policy(pvr, "global"), cfg)
    with pytest.raises(ValueError, match="did not record the image_size"):
        evaluate_policy(path, pvr, ENV, EvalConfig(n_rollouts=1, max_steps=2), tmp_path / "r.csv", tmp_path / "f.png")
