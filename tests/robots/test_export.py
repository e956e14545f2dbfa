"""Sim demos -> LeRobot dataset, read back with LeRobot's own reader: frames within the measured video
tolerance, every state and action value exactly, masks losslessly beside it."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from afa.robots.export import IMAGE_KEY, export_demos
from afa.robots.source import MASKS_FILE


@pytest.fixture(scope="module")
def sim_demos(tmp_path_factory):
    """Real scripted-expert demos of button-press-wall at 48 px on corner2 (LeRobot's MetaWorld camera)."""
    from afa.sim.demos import DemoConfig, generate_demos
    from afa.sim.metaworld import EnvConfig

    path = tmp_path_factory.mktemp("demos") / "button-press-wall-v3.h5"
    generate_demos(DemoConfig(n_episodes=1, max_steps=60, max_tries_factor=4),
                   EnvConfig(task="button-press-wall-v3", camera="corner2", image_size=48, shadows=False),
                   path, progress=False)
    return path


def test_export_reads_back_through_lerobot(sim_demos, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out = tmp_path / "lerobot" / "button-press-wall-v3"
    stats = export_demos(sim_demos, out, progress=False)
    assert stats["n_frames"] == 60 and stats["repo_id"] == "afa/button-press-wall-v3"
    assert not list(tmp_path.glob("lerobot/.*"))  # no temporary folder left behind
    ds = LeRobotDataset("afa/button-press-wall-v3", root=out, return_uint8=True)
    assert ds.fps == 80 and ds.meta.camera_keys == [IMAGE_KEY] and ds.meta.total_episodes == 1
    with h5py.File(sim_demos, "r") as f:
        images, proprio, actions = f["images"][:], f["proprio"][:], f["actions"][:]
        masks = f["masks"][:]
    assert len(ds) == len(images)
    dec = np.stack([ds[i][IMAGE_KEY].permute(1, 2, 0).numpy() for i in range(len(ds))]).astype(int)
    state = np.stack([ds[i]["observation.state"].numpy() for i in range(len(ds))])
    action = np.stack([ds[i]["action"].numpy() for i in range(len(ds))])
    np.testing.assert_array_equal(state, proprio)  # exact
    np.testing.assert_array_equal(action, actions)
    err = np.abs(dec - images).mean(axis=(1, 2, 3))
    # Measured (48 px, SVT-AV1 preset 8, CRF 20): mean |error| 3.4 of 255 over frames, worst frame 3.7.
    assert err.mean() < 4.5 and err.max() < 6, (err.mean(), err.max())
    to_prev = np.abs(dec[1:] - images[:-1]).mean(axis=(1, 2, 3))
    assert (to_prev < err[1:]).sum() <= 3  # frames are where they belong (LeRobot's default encoder: 30 of 59)
    with h5py.File(out / MASKS_FILE, "r") as m:
        np.testing.assert_array_equal(m["masks"][:], masks)
        assert m["index"][:].tolist() == list(range(60)) and m["frame_index"][-1] == 59


def test_exported_dataset_imports_back_with_its_masks(sim_demos, tmp_path):
    from afa.robots.importer import import_split
    from afa.robots.source import RealDataset

    out = tmp_path / "button-press-wall-v3"
    export_demos(sim_demos, out, progress=False)
    ds = RealDataset(name="bpw", root=str(out), camera=IMAGE_KEY, train_episodes=(0,), fps=80, masks=True)
    back = tmp_path / "bpw.h5"
    import_split(ds, "train", back, progress=False)
    with h5py.File(sim_demos, "r") as a, h5py.File(back, "r") as b:
        for key in ("masks", "proprio", "actions", "episode", "step"):
            np.testing.assert_array_equal(b[key][:], a[key][:])
        err = np.abs(b["images"][:].astype(int) - a["images"][:]).mean()
        assert err < 4.5, err
