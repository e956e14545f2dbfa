"""LeRobot's ACT in the tiny run: trained by LeRobot's trainer, loaded as LeRobot's class, evaluated on the
scenes the poolings meet, reported beside them."""

from __future__ import annotations

import json

import pandas as pd
import pytest

TASK = "button-press-wall-v3"


@pytest.fixture(scope="module")
def run(tiny_run):
    workdir, res = tiny_run
    assert res.returncode == 0, res.stderr[-3000:]
    return workdir


def test_checkpoint_is_lerobots_own_and_acts(run):
    import numpy as np
    from lerobot.envs.utils import preprocess_observation
    from lerobot.policies.act.modeling_act import ACTPolicy

    from afa.baselines import load_baseline

    ckpt = run / f"results/baselines/act/{TASK}/seed0"
    assert json.loads((ckpt / "train_config.json").read_text())["steps"] == 2  # written by lerobot-train
    policy, pre, post, meta = load_baseline(ckpt)
    assert type(policy) is ACTPolicy and meta["backbone"] == "scratch" and meta["random_init"] is True
    obs = preprocess_observation({"pixels": np.zeros((64, 64, 3), np.uint8), "agent_pos": np.zeros(4, np.float32)})
    obs["task"] = [TASK]
    policy.reset()
    action = post(policy.select_action(pre(obs)))
    assert tuple(action.shape) == (1, 4) and bool(action.isfinite().all())


def test_rollouts_meet_the_poolings_scenes(run):
    act = pd.read_csv(run / f"results/eval/lerobot/act/{TASK}/seed1/rollouts.csv")
    afa = pd.read_csv(run / f"results/eval/efficientnet_lite0/afa/{TASK}/seed1/rollouts.csv")
    assert set(act["pvr"]) == {"lerobot"} and set(act["pooling"]) == {"act"} and set(act["random_init"]) == {1}
    key = ["domain", "rollout"]
    merged = act.merge(afa, on=key, suffixes=("_act", "_afa"))
    assert len(merged) == len(act) == len(afa) == 4  # 4 domains x 1 rollout
    assert (merged["scene_act"] == merged["scene_afa"]).all()


def test_evaluation_does_not_depend_on_the_slots(run, tmp_path):
    from afa.core.config import EvalConfig
    from afa.evaluation.baselines import evaluate_baseline
    from afa.sim.metaworld import EnvConfig

    ref = pd.read_csv(run / f"results/eval/lerobot/act/{TASK}/seed0/rollouts.csv")
    env = EnvConfig(task=TASK, camera="corner", image_size=64, shadows=False, multisample=False)
    cfg = EvalConfig(domains=("id", "lighting"), n_rollouts=1, max_steps=6, n_envs=2, device="cpu")
    rows = pd.DataFrame(evaluate_baseline(run / f"results/baselines/act/{TASK}/seed0", env, cfg, tmp_path / "r.csv",
                                          tmp_path / "f.png", progress=False))  # fmt: skip
    cols = ["domain", "rollout", "success", "steps", "scene"]
    want = ref[ref["domain"].isin(["id", "lighting"])][cols].reset_index(drop=True)
    pd.testing.assert_frame_equal(rows[cols].reset_index(drop=True), want, check_dtype=False)


def test_tables_have_the_act_row_and_afa_minus_act(run):
    table = pd.read_csv(run / "reports/table_success.csv")
    act = table[(table["pvr"] == "lerobot") & (table["pooling"] == "act")]
    assert len(act) > 0 and act["random_init"].all()
    paired = pd.read_csv(run / "reports/table_success_paired.csv")
    vs = paired[(paired["treated"] == "afa") & (paired["baseline"] == "act")]
    assert set(vs["pvr"]) >= {"efficientnet_lite0"} and "lerobot" not in set(vs["pvr"])
    md = (run / "reports/table_success.md").read_text()
    assert "ACT (LeRobot)" in md and "PVR+AFA minus ACT (LeRobot)" in md
