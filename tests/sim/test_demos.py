import json
import os

import h5py
import numpy as np
import pytest

from afa.sim.demos import DemoConfig, generate_demos
from afa.sim.metaworld import EnvConfig, layout_seed

os.environ.setdefault("MUJOCO_GL", "egl")
pytestmark = pytest.mark.filterwarnings("ignore:Constant")

# button-press-wall: the expert succeeds after ~60 steps; 70 steps at 48 px keeps this fast
CFG = DemoConfig(n_episodes=2, max_steps=70, max_tries_factor=2)
ENV = EnvConfig("button-press-wall-v3", image_size=48, shadows=False)


@pytest.mark.parametrize("key", ["n_episodes", "max_steps", "max_tries_factor", "n_val_episodes"])
@pytest.mark.parametrize("bad", [-3, 2.5, True])
def test_demo_config_rejects_bad_values(key, bad):
    with pytest.raises(ValueError, match=key):
        DemoConfig(**{key: bad})


@pytest.mark.parametrize("key", ["n_episodes", "max_steps", "max_tries_factor"])
def test_demo_config_rejects_zero(key):
    with pytest.raises(ValueError, match=key):
        DemoConfig(**{key: 0})


def test_validation_demos_use_their_own_layouts(tmp_path, two_runs):
    cfg = DemoConfig(n_episodes=2, max_steps=70, max_tries_factor=2, n_val_episodes=1)
    stats = generate_demos(cfg, ENV, tmp_path / "val.h5", progress=False, split="val")
    assert stats["split"] == "val" and stats["n_episodes"] == 1
    train_path = two_runs[1][0]
    with h5py.File(tmp_path / "val.h5", "r") as v, h5py.File(train_path, "r") as t:
        assert v.attrs["split"] == "val" and v.attrs["n_episodes_requested"] == 1
        seeds = v["episodes/layout_seed"][:]
        np.testing.assert_array_equal(seeds, [layout_seed(ENV.task, "val", int(i)) for i in v["episodes/layout_index"][:]])
        assert not set(seeds) & set(t["episodes/layout_seed"][:])
        # another layout, so another first frame than every training episode's
        first = v["images"][0]
        assert all(not np.array_equal(first, t["images"][o]) for o in t["episodes/offsets"][:-1])
    with pytest.raises(ValueError, match="n_val_episodes is 0"):
        generate_demos(CFG, ENV, tmp_path / "none.h5", progress=False, split="val")
    with pytest.raises(ValueError, match="'train' or 'val'"):
        generate_demos(cfg, ENV, tmp_path / "eval.h5", progress=False, split="eval")


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("demos")
    stats = [generate_demos(CFG, ENV, d / f"run{i}.h5", progress=False) for i in range(2)]
    return stats, [d / "run0.h5", d / "run1.h5"]


def test_schema(two_runs):
    (stats, _), path = two_runs[0], two_runs[1][0]
    with h5py.File(path, "r") as f:
        n = f["actions"].shape[0]
        e = f.attrs["n_episodes"]
        assert e == stats["n_episodes"] and 1 <= e <= CFG.n_episodes
        assert f["images"].shape == (n, 48, 48, 3) and f["images"].dtype == np.uint8
        assert f["images"].chunks == (1, 48, 48, 3) and f["images"].compression == "gzip"
        assert f["masks"].shape == (n, 48, 48) and f["masks"].compression == "gzip"
        assert set(np.unique(f["masks"][:])) == {0, 1, 2}
        for key, dtype, shape in [
            ("proprio", np.float32, (n, 4)),
            ("actions", np.float32, (n, 4)),
            ("success", np.bool_, (n,)),
            ("episode", np.int32, (n,)),
            ("step", np.int32, (n,)),
        ]:
            assert f[key].dtype == dtype and f[key].shape == shape, key
        offsets = f["episodes/offsets"][:]
        assert offsets.dtype == np.int64 and offsets[0] == 0 and offsets[-1] == n and len(offsets) == e + 1
        idx = f["episodes/layout_index"][:]
        assert idx.dtype == np.int32 and len(idx) == e and np.all(np.diff(idx) > 0)
        np.testing.assert_array_equal(
            f["episodes/layout_seed"][:], [layout_seed(ENV.task, "train", int(i)) for i in idx]
        )
        ep, step, success = f["episode"][:], f["step"][:], f["success"][:]
        for k in range(e):
            sl = slice(offsets[k], offsets[k + 1])
            assert np.all(ep[sl] == k) and np.array_equal(step[sl], np.arange(offsets[k + 1] - offsets[k]))
            assert success[sl].any()  # only successful demos are kept
        assert np.all(np.abs(f["actions"][:]) <= 1)
        a = f.attrs
        assert (a["task"], a["camera"], a["image_size"]) == (ENV.task, "corner", 48)
        assert a["n_tries"] == stats["n_tries"] >= e and a["max_steps"] == 70
        assert a["metaworld_version"] == "3.1.1" and a["mujoco_version"].startswith("3.")
        assert json.loads(a["config"])["demos"] == {"n_episodes": 2, "max_steps": 70, "max_tries_factor": 2,
                                                    "n_val_episodes": 0}
        assert a["split"] == "train"
        assert "afa_version" in a


def test_same_config_gives_bit_identical_demos(two_runs):
    p0, p1 = two_runs[1]
    with h5py.File(p0, "r") as a, h5py.File(p1, "r") as b:
        for key in (
            "images",
            "masks",
            "proprio",
            "actions",
            "success",
            "episode",
            "step",
            "episodes/offsets",
            "episodes/layout_seed",
        ):
            np.testing.assert_array_equal(a[key][:], b[key][:], err_msg=key)
        # and the episodes are not copies of one another
        off = a["episodes/offsets"][:]
        if len(off) > 2:
            assert not np.array_equal(a["images"][off[0]], a["images"][off[1]])
            assert not np.array_equal(a["proprio"][off[0] + 30], a["proprio"][off[1] + 30])


def test_no_file_left_when_the_expert_always_fails(tmp_path):
    out = tmp_path / "fail.h5"
    with pytest.raises(RuntimeError, match="failed all 1 tries"):
        generate_demos(DemoConfig(1, 5, 1), ENV, out, progress=False)
    assert list(tmp_path.iterdir()) == []
