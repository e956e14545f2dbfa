"""afa.io: atomic writes, errors that name the broken file and its rebuild command, safe checkpoint reads,
byte-identical checkpoints, boolean parsing and the rollout table's checks."""

from __future__ import annotations

import csv
import pickle

import h5py
import numpy as np
import pytest

from afa.io import (
    ArtifactError,
    atomic_path,
    display_label,
    open_h5,
    parse_bool,
    plain_attrs,
    stale_temporaries,
)
from afa.io.checkpoint import read_checkpoint
from afa.io.rollouts import COLUMNS as ROLLOUT_COLUMNS
from afa.io.rollouts import load_rollouts, write_rollouts


# --------------------------------------------------------------------------------------------------
# atomic_path
# --------------------------------------------------------------------------------------------------
def test_atomic_path_removes_its_own_stale_temporary_only(tmp_path):
    out = tmp_path / "task.h5"
    own = tmp_path / ".task.abcd1234.tmp.h5"
    other = tmp_path / ".other.abcd1234.tmp.h5"  # a temporary of another output in the same folder
    near = tmp_path / ".task2.abcd1234.tmp.h5"  # same prefix, another output
    plain = tmp_path / "task.h5.bak"
    for p in (own, other, near, plain):
        p.write_bytes(b"partial")
    assert stale_temporaries(out) == [own]
    with atomic_path(out) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".task.") and tmp.name.endswith(".tmp.h5")
        assert not own.exists()  # removed before the write starts
        tmp.write_bytes(b"complete")
    assert out.read_bytes() == b"complete"
    assert other.exists() and near.exists() and plain.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([out.name, other.name, near.name, plain.name])


def test_atomic_path_leaves_the_destination_untouched_on_failure(tmp_path):
    out = tmp_path / "sub" / "table.csv"
    with atomic_path(out) as tmp:
        tmp.write_text("old\n")
    with pytest.raises(KeyError):
        with atomic_path(out) as tmp:
            tmp.write_text("half")
            raise KeyError("killed")
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in out.parent.iterdir()) == ["table.csv"]  # no temporary left
    with pytest.raises(RuntimeError, match="nothing was written"):
        with atomic_path(out):
            pass
    assert out.read_text() == "old\n"


# --------------------------------------------------------------------------------------------------
# open_h5
# --------------------------------------------------------------------------------------------------
def _h5(path, n=64):
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f.create_dataset("x", data=np.arange(n * 256, dtype=np.float64).reshape(n, 256))
        f.attrs["task"] = "drawer-open-v3"
    return path


def test_open_h5_reads_a_good_file(tmp_path):
    path = _h5(tmp_path / "ok.h5")
    with open_h5(path, "feature cache", "features") as f:
        assert f["x"].shape == (64, 256)
        assert plain_attrs(f.attrs) == {"task": "drawer-open-v3"}


def test_open_h5_on_a_truncated_file_names_the_file_and_the_rebuild_command(tmp_path):
    path = _h5(tmp_path / "features" / "drawer-open-v3.h5")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # a writer killed half-way, without atomic_path
    with pytest.raises(ArtifactError) as err:
        with open_h5(path, "feature cache", "features") as f:
            f["x"][...]
    msg = str(err.value)
    assert str(path) in msg and "feature cache" in msg and "rule `features`" in msg
    assert f"snakemake --cores 2 --force {path}" in msg


def test_open_h5_on_a_file_that_is_not_hdf5(tmp_path):
    path = tmp_path / "frames.h5"
    path.write_text("not hdf5")
    with pytest.raises(ArtifactError, match=r"frames\.h5.*snakemake --cores 2 --force"):
        with open_h5(path, "analysis frames", "analysis_frames"):
            pass


def test_open_h5_on_a_missing_file_names_the_rule(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"rule `demos`.*--force"):
        with open_h5(tmp_path / "none.h5", "demonstrations", "demos"):
            pass


def test_open_h5_names_the_file_when_a_dataset_is_absent_and_passes_other_errors_through(tmp_path):
    path = _h5(tmp_path / "ok.h5")
    with pytest.raises(ArtifactError, match=r"ok\.h5 \(feature cache\).*--force"):
        with open_h5(path, "feature cache", "features") as f:
            f["no_such_dataset"]
    with pytest.raises(KeyError) as err:  # a caller's own KeyError is not the file's fault
        with open_h5(path, "feature cache", "features"):
            {}["pooling"]
    assert not isinstance(err.value, ArtifactError)


# --------------------------------------------------------------------------------------------------
# policy checkpoints
# --------------------------------------------------------------------------------------------------
def _policy(seed=0):
    import torch

    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling

    torch.manual_seed(seed)
    return Policy(create_pooling("afa", 32, (4, 4)), hidden=(8, 8))


CONFIG = {"pvr": "random_vit_t16", "task": "drawer-open-v3", "seed": 0,
          "features_attrs": {"random_init": True, "weights_sha256": None}}  # fmt: skip


def test_save_policy_is_byte_identical_across_paths(tmp_path):
    import torch

    from afa.policy.model import load_policy, save_policy

    pol = _policy()
    a, b = tmp_path / "a" / "policy.pt", tmp_path / "b" / "other_name.pt"
    save_policy(a, pol, CONFIG)
    save_policy(b, pol, CONFIG)
    assert a.read_bytes() == b.read_bytes()
    save_policy(tmp_path / "c.pt", _policy(seed=1), CONFIG)  # other weights: other bytes
    assert (tmp_path / "c.pt").read_bytes() != a.read_bytes()
    back, cfg = load_policy(b)
    assert cfg["pvr"] == "random_vit_t16" and cfg["pooling"] == "afa"
    for (k, v), (k2, v2) in zip(pol.state_dict().items(), back.state_dict().items()):
        assert k == k2 and torch.equal(v, v2)


def test_read_checkpoint_on_a_truncated_file_names_it(tmp_path):
    from afa.policy.model import save_policy

    path = tmp_path / "seed0" / "policy.pt"
    save_policy(path, _policy(), CONFIG)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ArtifactError) as err:
        read_checkpoint(path)
    msg = str(err.value)
    assert str(path) in msg and f"snakemake --cores 2 --force {path}" in msg
    assert "weights_only=False" not in msg


class _Payload:
    """Unpickling this runs ``open(marker, "w")``: a stand-in for any code a hostile file would run."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


@pytest.mark.parametrize("fmt", ["torch", "pickle"])
def test_read_checkpoint_never_runs_a_pickled_payload(tmp_path, fmt):
    import torch

    marker = tmp_path / "payload_ran"
    path = tmp_path / "policy.pt"
    obj = {"state_dict": _Payload(marker), "config": {}}
    if fmt == "torch":
        torch.save(obj, path)
    else:
        with open(path, "wb") as f:
            pickle.dump(obj, f, protocol=2)
    assert not marker.exists()
    with pytest.raises(ArtifactError) as err:
        read_checkpoint(path)
    assert not marker.exists()
    msg = str(err.value)
    assert str(path) in msg and "not loaded" in msg and "--force" in msg
    assert "weights_only=False" not in msg
    # the payload is live: an ordinary unpickler runs it, so the checks above would see a leak
    pickle.loads(pickle.dumps(_Payload(tmp_path / "control")))
    assert (tmp_path / "control").exists()


def test_read_checkpoint_refuses_foreign_and_missing_files(tmp_path):
    import torch

    path = tmp_path / "policy.pt"
    torch.save({"weights": torch.zeros(2)}, path)
    with pytest.raises(ArtifactError, match=r"policy\.pt is not a policy checkpoint"):
        read_checkpoint(path)
    with pytest.raises(FileNotFoundError, match="rule `train`"):
        read_checkpoint(tmp_path / "none.pt")


# --------------------------------------------------------------------------------------------------
# values and labels
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("text", "value"), [("1", True), ("true", True), ("1.0", True), ("0", False),
                                             ("False", False), ("", False), (" TRUE ", True), (1, True),
                                             (0, False), (np.bool_(True), True)])  # fmt: skip
def test_parse_bool(text, value):
    assert parse_bool(text) is value


def test_parse_bool_refuses_other_text():
    with pytest.raises(ValueError, match="not a boolean"):
        parse_bool("maybe")


def test_display_label_marks_random_init_once():
    assert display_label("ViT-Ti/16", True) == "ViT-Ti/16 (random init)"
    assert display_label("ViT-Ti/16 (random init)", True) == "ViT-Ti/16 (random init)"
    assert display_label("ViT-Ti/16", False) == "ViT-Ti/16"


def test_plain_attrs_decodes_hdf5_values(tmp_path):
    with h5py.File(tmp_path / "a.h5", "w") as f:
        f.attrs["s"] = "x"
        f.attrs["b"] = np.bytes_(b"y")
        f.attrs["grid"] = np.array([14, 14])
        f.attrs["n"] = np.int64(3)
        a = plain_attrs(f.attrs)
    assert a == {"s": "x", "b": "y", "grid": [14, 14], "n": 3}
    assert type(a["n"]) is int and type(a["grid"]) is list


# --------------------------------------------------------------------------------------------------
# rollout tables
# --------------------------------------------------------------------------------------------------
def _rows(seed=0, random_init="0"):
    return [dict(pvr="dino", pooling="afa", task="drawer-open-v3", seed=seed, domain="id", rollout=i,
                 success=i % 2, steps=40, error="", scene="{}", random_init=random_init) for i in range(3)]  # fmt: skip


def test_rollout_table_round_trip(tmp_path):
    write_rollouts(tmp_path / "a.csv", _rows(0))
    write_rollouts(tmp_path / "b.csv", _rows(1, random_init="1.0"))
    df = load_rollouts([tmp_path / "a.csv", tmp_path / "b.csv"])
    assert list(df.columns) == list(ROLLOUT_COLUMNS) and len(df) == 6
    assert df["random_init"].tolist() == [False] * 3 + [True] * 3
    assert df["success"].tolist() == [0.0, 1.0, 0.0] * 2 and (df["error"] == "").all()


def test_load_rollouts_refuses_missing_columns(tmp_path):
    path = tmp_path / "old.csv"
    cols = [c for c in ROLLOUT_COLUMNS if c != "random_init"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(_rows())
    with pytest.raises(ArtifactError, match=r"old\.csv: missing columns \['random_init'\]"):
        load_rollouts([path])


def test_load_rollouts_refuses_duplicates(tmp_path):
    write_rollouts(tmp_path / "a.csv", _rows(0))
    write_rollouts(tmp_path / "b.csv", _rows(0))  # the same run twice, e.g. a copied folder
    with pytest.raises(ValueError, match="duplicated rollouts"):
        load_rollouts([tmp_path / "a.csv", tmp_path / "b.csv"])
    with pytest.raises(ValueError, match="no rollout tables"):
        load_rollouts([])
    with pytest.raises(FileNotFoundError, match="rule `evaluate`"):
        load_rollouts([tmp_path / "none.csv"])
