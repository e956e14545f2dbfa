"""The twin's diagnostic ladder and the fixes it led to: hand-checked cases for each piece, and the ladder at
tiny size from a recording (2 s of CPU per piece; the last test runs the whole ladder and is slow)."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import import_features_train  # noqa: E402

from afa.sim.so101 import TwinSim, sample_layout  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    with TwinSim(96, 96) as s:
        yield s


def test_holds_end_on_the_observed_gripper_not_on_a_step_count(sim):
    """The close ends at the first step whose measured gripper is at or below GRIP_CLOSED_AT (after one close
    command), the open at the first at or above GRIP_OPEN_AT: the switch is a function of what a policy sees."""
    from afa.sim.so101.expert import GRIP_CLOSED_AT, GRIP_OPEN_AT, Expert, Phase

    sim.reset(sample_layout("id", 0, 2))
    expert = Expert(sim)
    trace = []
    for _ in range(80):
        grip = float(sim.joints[5])
        before = expert.phase
        sim.step(expert.act())
        trace.append((before, expert.phase, grip))
        if expert.done:
            break
    assert sim.score() == 1.0
    for phase, nxt, limit, ok in ((Phase.CLOSE, Phase.LIFT, GRIP_CLOSED_AT, lambda g, lim: g <= lim),
                                  (Phase.OPEN, Phase.RETREAT, GRIP_OPEN_AT, lambda g, lim: g >= lim)):
        in_hold = [(b, a, g) for b, a, g in trace if b is phase or a is phase]
        ended = [g for b, a, g in in_hold if b is phase and a is not phase]
        assert len(ended) == 1 and ok(ended[0], limit), (phase, in_hold)
        stayed = [g for b, a, g in in_hold if a is phase][1:]  # after the first command of the hold
        assert all(not ok(g, limit) for g in stayed), (phase, stayed)
        assert any(a is nxt for _, a, _ in trace)


def test_the_start_pose_leaves_the_box_in_the_top_cameras_view(sim):
    """The home pose (arm drawn in) hides none of the box from the top camera: every layout shows at least
    90% of the pixels the box covers with the arm out of the way."""
    import mujoco

    counts, free = [], []
    for r in range(8):
        sim.reset(sample_layout("id", 1000, r))
        counts.append(int((sim.masks("top") == 2).sum()))
        sim.data.qpos[sim.qadr[1]] = -1.7  # shoulder lifted back out of the frame's way
        mujoco.mj_kinematics(sim.model, sim.data)
        free.append(int((sim.masks("top") == 2).sum()))
    ratio = np.asarray(counts) / np.asarray(free)
    assert ratio.min() >= 0.9, ratio


def test_colour_centroid_of_a_drawn_square():
    from afa.robots.twin_diagnostics import colour_centroids

    img = np.full((2, 50, 40, 3), 200, np.uint8)
    img[0, 10:20, 30:36] = (10, 20, 230)  # blue: rows 10..19, columns 30..35
    u, v = colour_centroids(img)[0, :2]
    assert u == pytest.approx(32.5 / 40) and v == pytest.approx(14.5 / 50)
    assert colour_centroids(img)[1, :2].tolist() == [0.0, 0.0]  # no blue pixel


def test_sensitivity_is_zero_for_a_policy_blind_to_the_image_and_positive_otherwise():
    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling
    from afa.robots.twin_diagnostics import image_sensitivity

    torch.manual_seed(0)
    n_ep, T = 4, 3
    episode, step = np.repeat(np.arange(n_ep), T), np.tile(np.arange(T), n_ep)
    g, p = torch.randn(n_ep * T, 8), torch.randn(n_ep * T, 6)
    actions = torch.randn(n_ep * T, 6)
    pol = Policy(create_pooling("global", 8), proprio_dim=6, action_dim=6, hidden=(16,)).eval()
    s = image_sensitivity(pol, None, g, p, actions, episode, step)
    assert s["n"] == n_ep * T and s["ratio"] > 0
    with torch.no_grad():
        pol.mlp[0].weight[:, :8] = 0.0  # the image columns of the first layer: the policy cannot see it
    s = image_sensitivity(pol, None, g, p, actions, episode, step)
    assert s["policy_change"] == pytest.approx(0.0, abs=1e-7) and s["expert_change"] > 0


def test_pre_grasp_frames_end_at_each_episodes_first_closing_command():
    from afa.robots.twin_diagnostics import _pre_grasp

    grip = np.array([60, 60, 0, 0, 60, 60, 60, 0], np.float32)
    actions = np.zeros((8, 6), np.float32)
    actions[:, 5] = grip
    episode = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    assert _pre_grasp(actions, episode).tolist() == [True, True, False, False, True, True, True, False]


def test_replay_matches_the_recorders_expert_and_feeds_both_state_policies(sim):
    from afa.core.config import TrainConfig
    from afa.robots.twin_diagnostics import replay_expert, rollout_state_policy, train_state_policy
    from afa.sim.so101 import run_expert

    layouts = [sample_layout("id", 1000, r) for r in range(2)]
    rep = replay_expert(layouts, 80, sim)
    seen = []
    run_expert(sim, layouts[1], 80, lambda s, a, e: seen.append((s.joints.copy(), a.copy())))
    mine = rep.episode == 1
    assert rep.scores == [1.0, 1.0] and mine.sum() == len(seen)
    np.testing.assert_allclose(rep.state[mine], [s for s, _ in seen], atol=1e-9)
    np.testing.assert_allclose(rep.action[mine], [a for _, a in seen], atol=1e-9)
    assert {"close", "lift", "carry", "open"} <= set(rep.phase)
    cfg = TrainConfig(steps=20, batch_size=16, lr=1e-3, warmup_steps=2, hidden=(16, 16), eval_every=10, device="cpu")
    for kind in ("privileged", "proprio"):
        res = train_state_policy(rep, kind, cfg)
        out = rollout_state_policy(res.policy, kind, layouts[:1], 3, sim)
        assert len(res.curve) == 2 and set(out[0]) == {"score", "lifted", "placed"}
    with pytest.raises(ValueError, match="unknown state policy"):
        train_state_policy(rep, "oracle", cfg)


def test_paired_difference_pairs_by_scene_and_refuses_unpaired_rollouts():
    import pandas as pd

    from afa.core.stats import sign_flip_pvalue
    from afa.robots.twin_table import paired_difference

    rows = []
    for pooling, scores in (("afa", [1, 1, 0.5, 0, 1, 1]), ("global", [0, 1, 0, 0, 0.5, 1])):
        for k, sc in enumerate(scores):
            rows.append({"pvr": "p", "pooling": pooling, "domain": "ood", "seed": k // 3, "rollout": k % 3,
                         "score": sc})
    df = pd.DataFrame(rows).sample(frac=1, random_state=0)  # row order must not matter: pairs join on labels
    x = paired_difference(df, "p", "ood", reps=200)
    d = np.array([1, 0, 0.5, 0, 0.5, 0])
    assert x["difference"] == pytest.approx(100 * d.mean()) and x["n_pairs"] == 6 and x["n_seeds"] == 2
    assert x["p_sign_flip"] == pytest.approx(sign_flip_pvalue(d)) and x["ci_low"] <= x["difference"] <= x["ci_high"]
    with pytest.raises(ValueError, match=r"unpaired: \[\(1, 2\)\]"):
        paired_difference(df.drop(df[(df.pooling == "global") & (df.seed == 1) & (df.rollout == 2)].index), "p", "ood")
    assert paired_difference(df, "p", "id") is None


@pytest.mark.slow
def test_the_ladder_end_to_end_at_tiny_size(tmp_path):
    """Record -> import -> features -> both poolings trained -> in-domain rollouts -> every rung of the ladder
    (48 x 48 frames, a random-weight ViT, 30 training steps): each rung writes its rows, the report its files."""
    import pandas as pd

    from afa.policy.train import TrainConfig
    from afa.robots.source import RealDataset
    from afa.robots.twin_diagnostics import run_ladder
    from afa.robots.twin_eval import evaluate_twin
    from afa.sim.so101 import record_demos

    root = tmp_path / "so101_twin"
    record_demos(root, n_episodes=5, height=48, width=48, video=False)
    ds = RealDataset.from_dict({"name": "so101_twin", "root": str(root), "camera": "observation.images.top",
                                "fps": 10, "masks": True, "train_episodes": [0, 1, 2, 3], "test_episodes": [4]})
    cfg = TrainConfig(steps=30, batch_size=16, lr=3e-3, warmup_steps=5, hidden=(32, 32), eval_every=10,
                      device="cpu", feature_norm=True)
    paths, policies = import_features_train(ds, tmp_path, "random_vit_t16", cfg)
    evals = []
    for pooling, outs in policies.items():
        evals.append(tmp_path / f"{pooling}_id.csv")
        evaluate_twin("twin", outs, ["id"], 2, 3, evals[-1], height=48, width=48)
    out = tmp_path / "report"
    rows = run_ladder(root, paths["train"][0], paths["test"][0], paths["train"][1], paths["test"][1],
                      {p: [str(o) for o in outs] for p, outs in policies.items()}, evals, out / "d.md", out / "d.csv",
                      out / "d.png", cfg, max_steps=3, demo_max_steps=80, n_train_layouts=1, height=48, width=48,
                      n_tolerance=1)
    df = pd.read_csv(out / "d.csv")
    assert len(df) == len(rows) and set(df["rung"]) == {"0 grasp tolerance", "1 fit", "2 closed loop",
                                                        "3 state policy", "4 probe", "5 sensitivity"}
    assert {"privileged", "proprio"} <= set(df["subject"])
    probe = df[(df["rung"] == "4 probe") & (df["measure"] == "box position error (mm)")]
    assert {"PVR global feature", "flattened tokens", "colour centroid", "afa pooled output",
            "predict the mean"} == set(probe["subject"]) and (probe["value"] > 0).all()
    assert (out / "d.png").stat().st_size > 0 and "| 3 state policy | privileged |" in (out / "d.md").read_text()
