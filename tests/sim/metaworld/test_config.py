import subprocess
import sys

import pytest

from afa.sim.metaworld import CAMERAS, SPLITS, TASKS, EnvConfig, layout_seed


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
    code = "import sys, afa.sim.metaworld; assert 'mujoco' not in sys.modules and 'metaworld' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_layout_seeds_are_distinct_across_splits_tasks_indices():
    seeds = {layout_seed(t, s, i) for t in TASKS for s in SPLITS for i in range(200)}
    assert len(seeds) == len(TASKS) * len(SPLITS) * 200
    assert all(0 <= s < 2**63 for s in seeds)
    with pytest.raises(ValueError, match="split"):
        layout_seed("box-close-v3", "test", 0)


def test_val_layouts_are_disjoint_from_train_and_eval():
    # Indices spread over the whole allowed range, not only the first few.
    idx = [0, 1, 2, 24, 25, 1000, 2**20, 2**29, 2**30 - 1]
    for task in TASKS:
        val = {layout_seed(task, "val", i) for i in idx}
        other = {layout_seed(task, s, i) for s in ("train", "eval") for i in idx}
        assert len(val) == len(idx) and not val & other
    assert "val" in SPLITS
    with pytest.raises(ValueError, match="2\\*\\*30"):
        layout_seed("box-close-v3", "val", 2**30)


def test_train_and_eval_layout_seeds_keep_their_two_split_values():
    # The reference: bit 62 the split (train 0, eval 1), bits 31-61 the task hash, bits 0-30 the index.
    from afa.core.utils import stable_hash

    for split, bit in (("train", 0), ("eval", 1)):
        for i in (0, 7, 2**29):
            assert layout_seed("drawer-open-v3", split, i) == (bit << 62) | (stable_hash("layout", "drawer-open-v3") << 31) | i
