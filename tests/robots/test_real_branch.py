"""The real-robot branch end to end on a tiny LeRobot-format dataset: import -> features -> training with
action normalisation -> offline evaluation (table, figure, AFA attention on real frames) -> deploy loop."""

from __future__ import annotations

import h5py
import numpy as np
import pandas as pd
import pytest
import torch
from conftest import CAMERA, JOINTS, entry, import_features_train

from afa.policy.model import load_policy
from afa.policy.train import TrainConfig
from afa.robots.deploy import PolicyRunner, run_loop
from afa.robots.offline import (
    offline_errors,
    offline_table,
    plot_attention_real,
    plot_offline,
    write_offline_csv,
)
from afa.robots.source import RealDataset

PVR = "random_vit_t16"
SEEDS = (0, 1)


@pytest.fixture(scope="module")
def trained(tiny_so101, tmp_path_factory):
    """Demos of every split, their features and afa/pvr policies of two seeds (all in one folder)."""
    root = tmp_path_factory.mktemp("real")
    ds = RealDataset.from_dict(entry(tiny_so101))
    cfg = TrainConfig(steps=60, batch_size=16, lr=3e-3, warmup_steps=5, hidden=(32, 32),
                      eval_every=30, device="cpu")
    paths, policies = import_features_train(ds, root, PVR, cfg, seeds=SEEDS)
    return root, ds, paths, policies


def test_checkpoint_keeps_action_norm_and_lerobot_record(trained):
    _, _, paths, policies = trained
    policy, cfg = load_policy(policies["afa"][0])
    with h5py.File(paths["train"][0], "r") as d:
        a = torch.from_numpy(d["actions"][:])
    assert cfg["action_norm"] == "minmax"
    assert torch.allclose(policy.action_center, (a.amax(0) + a.amin(0)) / 2)
    assert cfg["lerobot"]["action_names"] == [f"{j}.pos" for j in JOINTS] and cfg["lerobot"]["fps"] == 10
    assert cfg["task"] == "tiny_so101" and cfg["pvr"] == PVR


def test_offline_errors_match_an_independent_computation(trained):
    _, _, paths, policies = trained
    demos, feats = paths["ood"]
    row = offline_errors(policies["afa"][1], feats, demos, tolerance=0.25)
    policy, _ = load_policy(policies["afa"][1])
    with h5py.File(demos, "r") as d, h5py.File(feats, "r") as f:
        act, prop = d["actions"][:].astype(np.float64), d["proprio"][:]
        tok, glob = f["tokens"][:], f["global"][:]
    with torch.no_grad():
        pred = policy.act(torch.from_numpy(tok), torch.from_numpy(glob), torch.from_numpy(prop),
                          deterministic=True).double().numpy()  # robot units
    center, scale = policy.action_center.double().numpy(), policy.action_scale.double().numpy()
    z_err = (pred - act) / scale  # normalised units: (pred - c) / s - (act - c) / s
    assert row["split"] == "ood" and row["n_frames"] == 20 and row["seed"] == 1
    assert row["mse"] == pytest.approx(np.mean(z_err**2), rel=1e-5)
    assert row["mse_raw"] == pytest.approx(np.mean((pred - act) ** 2), rel=1e-5)
    assert row["within_tol"] == pytest.approx(np.mean(np.all(np.abs(z_err) <= 0.25, axis=1)))
    assert center.shape == (6,)


def test_offline_table_figure_and_attention(trained, tmp_path):
    _, ds, paths, policies = trained
    csvs = []
    for pooling in ("global", "afa"):
        for split in ("test", "ood"):
            out = tmp_path / f"{pooling}-{split}.csv"
            rows = write_offline_csv(policies[pooling], paths[split][1], paths[split][0], out)
            assert [r["seed"] for r in rows] == list(SEEDS)
            csvs.append(out)
    table = offline_table(csvs, tmp_path / "table.csv", tmp_path / "table.md", reps=200)
    assert len(table) == 2 * 2 * 2  # (pvr, afa) x (test, ood) x (mse, within_tol)
    raw = pd.concat(map(pd.read_csv, csvs))
    for r in table.itertuples():
        vals = raw[(raw.pooling == r.pooling) & (raw.split == r.split)][r.metric].to_numpy()
        assert r.iqm == pytest.approx(np.mean(vals))  # IQM of two runs is their mean
        assert vals.min() - 1e-12 <= r.ci_low <= r.iqm <= r.ci_high <= vals.max() + 1e-12
    md = (tmp_path / "table.md").read_text()
    assert "Not a success rate" in md and "out-of-domain" in md
    plot_offline(tmp_path / "table.csv", tmp_path / "fig.pdf")
    splits = [(s, *paths[s]) for s in ("test", "ood")]
    plot_attention_real(policies["afa"][:1], splits, tmp_path / "fig_attention_real.pdf", frames_per_split=2)
    for name in ("fig.pdf", "fig_attention_real.pdf"):
        assert (tmp_path / name).read_bytes()[:4] == b"%PDF"
    # the paper's Fig. 6 pairs PVR (its own CLS attention) with PVR+AFA (the query's)
    plot_attention_real([policies["global"][0], policies["afa"][0]], splits, tmp_path / "both.pdf", frames_per_split=2)
    assert (tmp_path / "both.pdf").read_bytes()[:4] == b"%PDF"


class RecordedSO101:
    """Stands in for LeRobot's SO-101 follower: the Robot interface (observation dict in, action dict out),
    its camera and joints replayed from a recorded LeRobot dataset episode."""

    def __init__(self, root, episode: int, interrupt_at: int | None = None):
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        self.ds = LeRobotDataset("local/tiny_so101", root=root, episodes=[episode], return_uint8=True)
        self.names = [f"{j}.pos" for j in JOINTS]
        self.t, self.sent, self.connected, self.interrupt_at = 0, [], False, interrupt_at

    @property
    def observation_features(self) -> dict:
        return {**{n: float for n in self.names}, "front": (24, 32, 3)}

    @property
    def action_features(self) -> dict:
        return {n: float for n in self.names}

    @property
    def is_connected(self) -> bool:
        return self.connected

    def connect(self, calibrate: bool = True) -> None:
        self.connected = True

    def disconnect(self) -> None:
        self.connected = False

    def get_observation(self) -> dict:
        if not self.connected:
            raise RuntimeError("not connected")
        if self.interrupt_at is not None and self.t == self.interrupt_at:
            raise KeyboardInterrupt
        item = self.ds[min(self.t, len(self.ds) - 1)]
        self.t += 1
        obs = {n: float(v) for n, v in zip(self.names, item["observation.state"].tolist())}
        obs["front"] = item[CAMERA].permute(1, 2, 0).numpy()
        return obs

    def send_action(self, action: dict) -> dict:
        if not self.connected:
            raise RuntimeError("not connected")
        self.sent.append(dict(action))
        return action


def test_deploy_loop_drives_a_robot_interface(trained, tiny_so101):
    _, _, paths, policies = trained
    runner = PolicyRunner.load(str(policies["afa"][0]), max_step=5.0)
    assert runner.cameras == ("front",) and runner.fps == 10
    robot = RecordedSO101(tiny_so101, episode=3)
    runner.check_robot(robot)
    sleeps, clock = [], iter(np.arange(0, 100, 0.01))
    actions = run_loop(robot, runner, runner.fps, max_steps=6, clock=lambda: float(next(clock)), sleep=sleeps.append)
    assert len(robot.sent) == 6 and robot.sent == actions and not robot.is_connected
    assert sleeps == pytest.approx([0.1 - 0.01] * 6)  # paced at the dataset's 10 fps
    lo, hi = runner.low.numpy(), runner.high.numpy()
    for a in actions:
        v = np.array([a[f"{j}.pos"] for j in JOINTS])
        assert np.all(v >= lo - 1e-5) and np.all(v <= hi + 1e-5)  # within the training range
    # the deploy path gives the same actions as the policy on the cached features of those frames
    policy, _ = load_policy(policies["afa"][0])
    with h5py.File(paths["test"][0], "r") as d, h5py.File(paths["test"][1], "r") as f:
        ref = policy.act(torch.from_numpy(f["tokens"][:6]), torch.from_numpy(f["global"][:6]),
                         torch.from_numpy(d["proprio"][:6]), deterministic=True).clamp(runner.low, runner.high)
        state = d["proprio"][:6]
    ref = np.minimum(np.maximum(ref.numpy(), state - 5.0), state + 5.0)
    got = np.array([[a[f"{j}.pos"] for j in JOINTS] for a in actions])
    np.testing.assert_allclose(got, ref, atol=2e-2)  # float16 token cache vs float32 live tokens
    assert np.all(np.abs(got - state) <= 5.0 + 1e-5)


def test_deploy_dry_run_sends_nothing_and_ctrl_c_stops(trained, tiny_so101):
    _, _, _, policies = trained
    runner = PolicyRunner.load(str(policies["global"][0]))
    robot, lines = RecordedSO101(tiny_so101, episode=4), []
    run_loop(robot, runner, runner.fps, max_steps=3, dry_run=True, sleep=lambda s: None, echo=lines.append)
    assert robot.sent == [] and len(lines) == 3 and "shoulder_pan.pos=" in lines[0]
    robot = RecordedSO101(tiny_so101, episode=4, interrupt_at=2)
    out = run_loop(robot, runner, runner.fps, max_steps=None, sleep=lambda s: None, echo=lines.append)
    assert len(out) == 2 and len(robot.sent) == 2 and not robot.is_connected
    assert lines[-1] == "stopped by Ctrl-C after 2 steps"
    bad = RecordedSO101(tiny_so101, episode=4)
    bad.names = bad.names[:-1]
    with pytest.raises(ValueError, match="gripper.pos"):
        runner.check_robot(bad)


def test_relative_policy_offline_errors_and_deploy_bounds(trained, tiny_so101):
    """A policy of joint-target offsets (action_norm "relative") through the offline table and the deploy loop."""
    from afa.policy.train import train_policies

    root, _, paths, _ = trained
    cfg = TrainConfig(steps=30, batch_size=16, lr=3e-3, warmup_steps=5, hidden=(32, 32), eval_every=30, device="cpu")
    out = root / "policies-relative" / "seed0"
    train_policies(paths["train"][1], paths["train"][0], "global", [0], cfg, [out], progress=False,
                   stacked=False, action_norm="relative")
    policy, ckpt = load_policy(out / "policy.pt")
    with h5py.File(paths["train"][0], "r") as d:
        a_train = d["actions"][:]
    assert policy.action_relative and ckpt["action_norm"] == "relative"
    assert ckpt["action_bounds"]["low"] == pytest.approx(a_train.min(0).tolist())
    demos, feats = paths["ood"]
    row = offline_errors(out / "policy.pt", feats, demos, tolerance=0.25)
    with h5py.File(demos, "r") as d, h5py.File(feats, "r") as f:
        act, prop, glob = d["actions"][:].astype(np.float64), d["proprio"][:], f["global"][:]
    with torch.no_grad():
        pred = policy.act(None, torch.from_numpy(glob), torch.from_numpy(prop), deterministic=True).double().numpy()
    scale = policy.action_scale.double().numpy()
    assert row["mse_raw"] == pytest.approx(np.mean((pred - act) ** 2), rel=1e-5)  # in joint units
    assert row["mse"] == pytest.approx(np.mean(((pred - act) / scale) ** 2), rel=1e-5)  # in the offsets' units
    # deployment clamps to the targets' training range, not to the offsets'
    runner = PolicyRunner.load(str(out / "policy.pt"))
    np.testing.assert_allclose(runner.low.numpy(), a_train.min(0), atol=1e-4)
    np.testing.assert_allclose(runner.high.numpy(), a_train.max(0), atol=1e-4)
    robot = RecordedSO101(tiny_so101, episode=3)
    actions = run_loop(robot, runner, runner.fps, max_steps=3, clock=iter(np.arange(0, 100, 0.01)).__next__,
                       sleep=lambda s: None)
    with h5py.File(paths["test"][0], "r") as d, h5py.File(paths["test"][1], "r") as f:
        ref = policy.act(None, torch.from_numpy(f["global"][:3]), torch.from_numpy(d["proprio"][:3]),
                         deterministic=True).clamp(runner.low, runner.high).numpy()
    got = np.array([[a[f"{j}.pos"] for j in JOINTS] for a in actions])
    np.testing.assert_allclose(got, ref, atol=2e-2)  # the state added back: targets, not offsets
