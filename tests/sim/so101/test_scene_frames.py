"""Frames of the twin's evaluation scenes for the attention figure (afa.sim.so101.scenes)."""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from afa.io import demos as demos_file  # noqa: E402
from afa.sim.so101.scenes import scene_frames, write_scene_frames  # noqa: E402


def test_scene_frames_follow_the_expert_and_are_a_function_of_the_scene():
    a = scene_frames("id", 0, 0, 3, 32, 32)
    b = scene_frames("id", 0, 0, 3, 32, 32)
    for k in ("images", "proprio", "actions", "step"):
        np.testing.assert_array_equal(a[k], b[k])
    assert a["images"].shape == (3, 32, 32, 3) and a["images"].dtype == np.uint8
    assert a["step"][0] == 0 and np.all(np.diff(a["step"]) > 0)  # evenly spaced along the episode
    assert a["score"] == 1.0  # the expert completes the scene
    assert not np.array_equal(a["images"][0], a["images"][-1])  # the arm moved
    assert np.abs(a["proprio"][-1] - a["proprio"][0]).max() > 5  # degrees
    ood = scene_frames("ood", 0, 0, 1, 32, 32)
    assert not np.array_equal(ood["images"][0], a["images"][0])  # distractors and light


def test_written_scene_file_reads_as_demos_of_the_twin(tmp_path):
    out = tmp_path / "so101_twin-scenes-ood.h5"
    stats = write_scene_frames(out, "ood", 0, 2, 32, 40)
    d = demos_file.read_demos(out, ("images", "proprio", "actions", "episode", "step"))
    assert stats["frames"] == 2 and d["images"].shape == (2, 32, 40, 3) and d["proprio"].shape == (2, 6)
    assert d["attrs"]["task"] == "so101_twin" and d["attrs"]["split"] == "ood"
    assert list(d["episode"]) == [0, 0]
    assert not list(tmp_path.glob(".*"))  # nothing half-written beside it
