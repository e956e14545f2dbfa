"""Both tabletop twins through the real branch, closed loop: record (LeRobot's writer) -> LeRobotDataset with the
arm's names -> import -> features -> training with action normalisation -> the deploy loop and CLI driving the
twin -> the world's Table II counterpart; then the SO-101 twin's own: its attention figure and both cameras."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import import_features_train  # noqa: E402

from afa.robots.deploy import PolicyRunner, main, run_loop  # noqa: E402
from afa.robots.source import RealDataset, check_source  # noqa: E402

# The SO-101 chain (2 recorded episodes at 48 x 48, import, features, 30 training steps, 10 closed-loop
# rollouts) took 377 s on the shared 2-core machine (load ~12), the KUKA one (1 episode at 32 x 32) minutes:
# slow. tests/robots/test_twin_robot.py closes the loop fast (the expert as the runner).
pytestmark = pytest.mark.slow

PVR = "random_vit_t16"
H = W = 48
JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")
#: world -> (frame size, episodes recorded (the last held out when 2), cameras recorded, its joints, the task)
WORLDS = {
    "twin": (48, 2, None, JOINTS, "pick up the blue box"),
    "kuka": (32, 1, ("top",), tuple(f"lbr_iiwa_joint_{k}" for k in range(1, 8)), "push the red block"),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """world -> (root, dataset entry, recording stats, split paths, {pooling: policy.pt}), built on first use."""
    from afa.policy.train import TrainConfig
    from afa.sim.tabletop import get_world, record_demos

    built = {}

    def run(world: str):
        if world not in built:
            size, n, cameras, _, _ = WORLDS[world]
            w = get_world(world)
            root = tmp_path_factory.mktemp(world)
            stats = record_demos(w, root / w.dataset, n_episodes=n, height=size, width=size, cameras=cameras)
            ds = RealDataset.from_dict({"name": w.dataset, "root": str(root / w.dataset),
                                        "camera": "observation.images.top", "fps": 10, "masks": True,
                                        "train_episodes": [0], "test_episodes": list(range(1, n))})
            cfg = TrainConfig(steps=30, batch_size=16, lr=3e-3, warmup_steps=5, hidden=(32, 32), eval_every=30,
                              device="cpu")
            paths, trained = import_features_train(ds, root, PVR, cfg)
            built[world] = root, ds, stats, paths, {pooling: outs[0] for pooling, outs in trained.items()}
        return built[world]

    return run


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_demos_open_in_lerobot_with_the_arms_names(runs, world):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from afa.sim.tabletop import get_world

    w, (size, n, cameras, joints, task) = get_world(world), WORLDS[world]
    root, ds, stats, _, _ = runs(world)
    assert stats["episodes"] == n
    lds = LeRobotDataset(f"local/{w.dataset}", root=ds.path)
    names = [f"{j}.pos" for j in joints]
    assert lds.meta.features["observation.state"]["names"] == names
    assert lds.meta.features["action"]["names"] == names
    assert lds.meta.fps == 10 and lds.meta.robot_type == w.robot_type
    assert set(lds.meta.camera_keys) == {f"observation.images.{c}" for c in cameras or w.cameras}
    assert lds[0]["task"].startswith(task)
    facts = check_source(ds)
    assert facts["state_names"] == names and facts["image_shape"] == [size, size, 3]


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_deploy_loop_and_cli_drive_the_twin_closed_loop(runs, world, capsys):
    from afa.robots.twin import make_robot

    size, _, _, joints, _ = WORLDS[world]
    _, _, _, _, policies = runs(world)
    runner = PolicyRunner.load(str(policies["afa"]))
    robot = make_robot(world, "ood", 0, 0, cameras=runner.cameras, height=size, width=size)
    runner.check_robot(robot)
    start = robot.observation_features
    assert "top" in start and not set(start) & set(robot.world.cameras[1:])
    actions = run_loop(robot, runner, runner.fps, 4, clock=lambda: 0.0, sleep=lambda _s: None)
    assert len(actions) == 4 and list(actions[0]) == [f"{j}.pos" for j in joints]
    assert not robot.is_connected and robot.result["steps"] == 4 and robot.result["score"] in (0.0, 0.5, 1.0)
    low, high = runner.low.numpy(), runner.high.numpy()
    a = np.array([list(act.values()) for act in actions])
    assert (a >= low - 1e-4).all() and (a <= high + 1e-4).all()
    main(["--robot", world, "--policy", str(policies["global"]), "--domain", "lighting", "--steps", "3",
          "--height", str(size), "--width", str(size)])
    assert f"{world} lighting seed 0 rollout 0" in capsys.readouterr().out


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_closed_loop_table_ii(runs, world, tmp_path):
    from afa.robots.twin_eval import evaluate_twin
    from afa.robots.twin_table import twin_table
    from afa.sim.tabletop import get_world

    w, size = get_world(world), WORLDS[world][0]
    _, _, _, _, policies = runs(world)
    csvs = []
    for pooling, path in policies.items():
        out = tmp_path / f"{pooling}.csv"
        evaluate_twin(world, [path], ["id", "ood"], 2, 3, out, strip_dir=tmp_path / "strips" / pooling, height=size,
                      width=size)
        csvs.append(out)
    df = pd.read_csv(csvs[0])
    assert list(df.columns) == list(w.columns)
    assert len(df) == 4 and set(df["domain"]) == {"id", "ood"} and (df["steps"] == 3).all()
    assert (tmp_path / "strips" / "global" / "ood.png").is_file()
    table = twin_table(world, csvs, tmp_path / "t.md", tmp_path / "t.csv", reps=200)
    cell = table[(table.pooling == "afa") & (table.domain == "ood")].iloc[0]
    assert len(table) == 4 and cell.n_rollouts == 2 and cell.ci_low <= cell.score <= cell.ci_high
    md = (tmp_path / "t.md").read_text()
    assert "PVR+AFA" in md and f"{w.paper[('afa', 'ood')]:.1f}" in md and md.count(f"| {PVR} |") >= 2


def test_attention_figure_on_the_twin_scenes(runs, tmp_path):
    """fig_attention_twin's chain: scene frames -> the feature cache -> both policies' attention drawn."""
    from afa.pvr.features import extract_features
    from afa.robots.offline import _policy_row, plot_attention_real
    from afa.sim.so101.scenes import write_scene_frames

    _, _, _, _, policies = runs("twin")
    splits = []
    for domain in ("id", "ood"):
        demos = tmp_path / f"so101_twin-scenes-{domain}.h5"
        write_scene_frames(demos, domain, 0, 2, H, W)
        feats = tmp_path / "features" / f"so101_twin-scenes-{domain}.h5"
        extract_features(PVR, demos, feats, progress=False)
        splits.append((domain, str(demos), str(feats)))
    rows = {pooling: _policy_row(p, splits, 2) for pooling, p in policies.items()}
    # the ViT's CLS attention for the PVR's own feature, the query for AFA: 2 frames x 2 domains each
    assert {"global", "afa"} <= set(rows) and all(r is not None and len(r[1]) == 4 for r in rows.values())
    assert "PVR+AFA" in rows["afa"][0] and "PVR\n" in rows["global"][0]
    plot_attention_real(list(policies.values()), splits, tmp_path / "fig.pdf", frames_per_split=2, frames="twin")
    assert (tmp_path / "fig.pdf").read_bytes()[:4] == b"%PDF"


def test_both_cameras_side_by_side_from_import_to_the_deploy_loop(runs):
    """``twin.camera: both``: the importer places the views side by side, the cache is the joined grid, the
    policy trains on it and the deploy loop feeds it both of the twin's cameras in the same order."""
    import h5py

    from afa.io import features as features_file
    from afa.policy.train import TrainConfig
    from afa.robots.importer import import_split
    from afa.robots.twin import make_twin
    from afa.sim.so101.scenes import write_scene_frames

    root, ds, _, paths, _ = runs("twin")
    both = RealDataset.from_dict({**ds.to_dict(), "name": "so101_twin_both", "masks": False,
                                  "camera": ["observation.images.top", "observation.images.wrist"]})
    wrist = RealDataset.from_dict({**ds.to_dict(), "name": "so101_twin_wrist", "masks": False,
                                   "camera": "observation.images.wrist"})
    facts = check_source(both)
    assert facts["image_shape"] == [H, 2 * W, 3] and facts["views"] == 2
    import_split(wrist, "train", root / "wrist.h5", progress=False)
    cfg = TrainConfig(steps=5, batch_size=8, lr=3e-3, warmup_steps=1, hidden=(16,), eval_every=5, device="cpu")
    both_paths, trained = import_features_train(both, root / "both", PVR, cfg, poolings=("afa",))
    demos, feats = both_paths["train"]
    with h5py.File(demos) as f, h5py.File(paths["train"][0]) as t, h5py.File(root / "wrist.h5") as w:
        assert f.attrs["views"] == 2
        assert np.array_equal(f["images"][:], np.concatenate([t["images"][:], w["images"][:]], axis=2))
    pvr_grid = features_file.read_header(paths["train"][1]).grid
    assert tuple(features_file.read_header(feats).grid) == (pvr_grid[0], 2 * pvr_grid[1])
    scene = root / "scene-both.h5"
    write_scene_frames(scene, "id", 0, 2, H, W, camera="both")
    with h5py.File(scene) as f:
        assert f["images"].shape[1:] == (H, 2 * W, 3) and f.attrs["views"] == 2

    runner = PolicyRunner.load(str(trained["afa"][0]))
    assert runner.cameras == ("top", "wrist") and runner.pvr.grid == (pvr_grid[0], 2 * pvr_grid[1])
    robot = make_twin("id", 0, 0, cameras=runner.cameras, height=H, width=W)
    assert {"top", "wrist"} <= set(robot.observation_features)
    actions = run_loop(robot, runner, runner.fps, 3, clock=lambda: 0.0, sleep=lambda _s: None)
    assert len(actions) == 3 and robot.result["steps"] == 3
    with pytest.raises(ValueError, match="every camera the size of 'top'"):
        runner({"top": np.zeros((H, W, 3), np.uint8), "wrist": np.zeros((H, W + 2, 3), np.uint8),
                **{f"{j}.pos": 0.0 for j in JOINTS}})
