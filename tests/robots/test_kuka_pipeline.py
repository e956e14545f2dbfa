"""The KUKA pushing twin through the real branch, closed loop: record (LeRobot's writer) -> import -> features
-> training with action normalisation -> the deploy loop and CLI driving the twin -> the pushing table."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import import_features_train  # noqa: E402

from afa.robots.deploy import PolicyRunner, main, run_loop  # noqa: E402
from afa.robots.source import RealDataset, check_source  # noqa: E402

# The chain (one recorded episode at 32 x 32, import, features, 20 training steps, closed-loop episodes) is
# minutes on the shared 2-core machine: slow. test_kuka_twin_robot.py closes the loop fast (the expert as runner).
pytestmark = pytest.mark.slow

PVR = "random_vit_t16"
H = W = 32
NAMES = [f"lbr_iiwa_joint_{k}.pos" for k in range(1, 8)]


@pytest.fixture(scope="module")
def kuka_run(tmp_path_factory):
    from afa.policy.train import TrainConfig
    from afa.sim.kuka import record_demos

    root = tmp_path_factory.mktemp("kuka")
    record_demos(root / "kuka_push", n_episodes=1, height=H, width=W, cameras=("top",))
    ds = RealDataset.from_dict({"name": "kuka_push", "root": str(root / "kuka_push"),
                                "camera": "observation.images.top", "fps": 10, "masks": True,
                                "train_episodes": [0], "test_episodes": []})
    cfg = TrainConfig(steps=20, batch_size=16, lr=3e-3, warmup_steps=5, hidden=(32, 32), eval_every=20,
                      device="cpu")
    _, trained = import_features_train(ds, root, PVR, cfg)
    return ds, {pooling: outs[0] for pooling, outs in trained.items()}


def test_policies_drive_the_kuka_twin_through_the_deploy_loop_and_cli(kuka_run, capsys):
    from afa.robots.kuka_twin import make_kuka_twin

    ds, policies = kuka_run
    assert check_source(ds)["state_names"] == NAMES
    runner = PolicyRunner.load(str(policies["afa"]))
    robot = make_kuka_twin("ood", 0, 0, cameras=runner.cameras, height=H, width=W)
    runner.check_robot(robot)
    actions = run_loop(robot, runner, runner.fps, 3, clock=lambda: 0.0, sleep=lambda _s: None)
    assert len(actions) == 3 and list(actions[0]) == NAMES and robot.result["steps"] == 3
    a = np.array([list(act.values()) for act in actions])
    assert (a >= runner.low.numpy() - 1e-4).all() and (a <= runner.high.numpy() + 1e-4).all()
    main(["--robot", "kuka", "--policy", str(policies["global"]), "--domain", "lighting", "--steps", "2",
          "--height", str(H), "--width", str(W)])
    assert "kuka lighting seed 0 rollout 0" in capsys.readouterr().out


def test_closed_loop_pushing_table(kuka_run, tmp_path):
    from afa.robots.twin_eval import evaluate_twin
    from afa.robots.twin_table import twin_table

    _, policies = kuka_run
    csvs = []
    for pooling, path in policies.items():
        out = tmp_path / f"{pooling}.csv"
        evaluate_twin("kuka", [path], ["id", "ood"], 1, 2, out, strip_dir=tmp_path / "strips" / pooling, height=H, width=W)
        csvs.append(out)
    df = pd.read_csv(csvs[0])
    assert len(df) == 2 and set(df["domain"]) == {"id", "ood"} and (df["steps"] == 2).all()
    assert (tmp_path / "strips" / "global" / "ood.png").is_file()
    table = twin_table("kuka", csvs, tmp_path / "t.md", tmp_path / "t.csv", reps=200)
    assert len(table) == 4 and (tmp_path / "t.md").read_text().count("| random_vit_t16 |") == 2
