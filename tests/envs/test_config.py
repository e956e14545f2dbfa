import subprocess
import sys

import pytest

from afa.envs import CAMERAS, SPLITS, TASKS, EnvConfig, layout_seed


def test_ten_tasks_and_defaults():
    assert len(TASKS) == 10 and len(set(TASKS)) == 10
    cfg = EnvConfig("box-close-v3")
    assert (cfg.camera, cfg.image_size, cfg.shadows, cfg.multisample) == ("corner", 224, True, False)


def test_unknown_task_lists_valid_ones():
    with pytest.raises(ValueError, match="unknown task 'box-close-v2'") as e:
        EnvConfig("box-close-v2")
    assert all(t in str(e.value) for t in TASKS)


def test_unknown_camera_lists_valid_ones():
    with pytest.raises(ValueError, match="unknown camera 'front'") as e:
        EnvConfig("box-close-v3", camera="front")
    assert all(c in str(e.value) for c in CAMERAS)


def test_bad_image_size():
    with pytest.raises(ValueError, match="image_size"):
        EnvConfig("box-close-v3", image_size=0)


def test_import_does_not_load_the_simulator():
    code = "import sys, afa.envs; assert 'mujoco' not in sys.modules and 'metaworld' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_layout_seeds_are_distinct_across_splits_tasks_indices():
    seeds = {layout_seed(t, s, i) for t in TASKS for s in SPLITS for i in range(200)}
    assert len(seeds) == len(TASKS) * len(SPLITS) * 200
    assert all(0 <= s < 2**63 for s in seeds)
    with pytest.raises(ValueError, match="split"):
        layout_seed("box-close-v3", "test", 0)
