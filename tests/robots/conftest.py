"""Fixtures of the real-robot branch: a tiny SO-101-style dataset written through LeRobot's own writer."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from afa.core.sched import keep_scheduling

os.environ.setdefault("MUJOCO_GL", "egl")

JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")
CAMERA = "observation.images.front"
H, W, FPS, STEPS = 24, 32, 10, 10
IN_DOMAIN, OOD = (0, 1, 2, 3), (4, 5)


def tiny_frame(episode: int, t: int, ood: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(image, state, action) of one frame: a red cube whose position sets the joint targets.

    Out-of-domain frames have a brighter table and a blue distractor, as in the paper's real OOD scenes.
    """
    px, py = 3 + (3 * t + 2 * episode) % (W - 9), 3 + (2 * t + episode) % (H - 9)
    img = np.full((H, W, 3), 170 if ood else 90, np.uint8)
    img[py : py + 6, px : px + 6] = (220, 30, 30)
    if ood:
        img[H - 7 : H - 2, 1:6] = (30, 40, 220)
    state = np.array([px * 4.0, py * 5.0 - 30.0, 10.0 * np.sin(t), 45.0, -20.0 + t, 5.0 + episode],
                     np.float32)
    action = (state + np.array([8.0, -6.0, 3.0, 0.0, 1.0, 2.0 * (t % 2)], np.float32)).astype(np.float32)
    return img, state, action


def write_tiny_so101(root: Path, repo_id: str = "local/tiny_so101", fps: int = FPS) -> Path:
    """Six episodes of ten frames: 0-3 in-domain, 4-5 out-of-domain, as LeRobot records an SO-101.

    SVT-AV1 preset 8: at LeRobot's default preset every predicted frame of this synthetic clip decodes as
    a copy of the key frame before it (the codec skips the cube's motion), which would hide a real
    frame misalignment in the tests.
    """
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    names = [f"{j}.pos" for j in JOINTS]
    features = {
        CAMERA: {"dtype": "video", "shape": (H, W, 3), "names": ["height", "width", "channels"]},
        "observation.state": {"dtype": "float32", "shape": (6,), "names": names},
        "action": {"dtype": "float32", "shape": (6,), "names": names},
    }
    with keep_scheduling():  # SVT-AV1 leaves the thread real-time as root (afa.core.sched)
        ds = LeRobotDataset.create(repo_id, fps=fps, features=features, root=root, robot_type="so101_follower",
                                   use_videos=True, rgb_encoder=RGBEncoderConfig(preset=8))
        for ep in (*IN_DOMAIN, *OOD):
            for t in range(STEPS):
                img, state, action = tiny_frame(ep, t, ep in OOD)
                ds.add_frame({CAMERA: img, "observation.state": state, "action": action, "task": "pick the cube"})
            ds.save_episode()
        ds.finalize()
    return root


@pytest.fixture(scope="session")
def tiny_so101(tmp_path_factory) -> Path:
    return write_tiny_so101(tmp_path_factory.mktemp("lerobot") / "tiny_so101")


def entry(path: Path, **kw) -> dict:
    """A real_datasets entry for the tiny dataset (train 0-2, test 3, OOD 4-5)."""
    base = {"name": "tiny_so101", "root": str(path), "camera": CAMERA, "fps": FPS,
            "train_episodes": [0, 1, 2], "test_episodes": [3], "ood_episodes": list(OOD)}
    return {**base, **kw}


def import_features_train(ds, root: Path, pvr: str, cfg, seeds=(0,), poolings=("global", "afa")):
    """The real branch on a dataset entry, as its rules run it: every split imported to the demos layout,
    its features extracted, then one policy per (pooling, seed) trained with min-max action normalisation.

    Returns ({split: (demos, features)}, {pooling: [policy.pt of each seed]}).
    """
    from afa.policy.train import train_policies
    from afa.pvr.features import extract_features
    from afa.robots.importer import import_split

    paths = {}
    for split in ds.splits():
        name = ds.name if split == "train" else f"{ds.name}-{split}"
        demos = root / "demos" / f"{name}.h5"
        import_split(ds, split, demos, progress=False)
        feats = root / "features" / pvr / f"{name}.h5"
        extract_features(pvr, demos, feats, batch_size=16, device="cpu", progress=False)
        paths[split] = (demos, feats)
    policies = {}
    for pooling in poolings:
        outs = [root / "policies" / pvr / pooling / ds.name / f"seed{s}" for s in seeds]
        train_policies(paths["train"][1], paths["train"][0], pooling, list(seeds), cfg, outs, progress=False,
                       stacked=False, action_norm="minmax")
        policies[pooling] = [o / "policy.pt" for o in outs]
    return paths, policies
