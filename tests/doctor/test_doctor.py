"""The preflight: projected sizes against the formula and the real models, each failure with its fix."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import timm
import torch
import yaml

from afa.core.config import load_config
from afa.doctor import project_sizes, pvr_dims, run_checks
from afa.doctor.checks import _locked, check_cuda, check_disk, check_memory, check_weights
from afa.doctor.sizes import policy_bytes

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tiny():
    return load_config(ROOT / "tests/config/tiny.yaml")


def test_dims_are_those_of_the_real_network():
    net = timm.create_model("vit_tiny_patch16_224", pretrained=False).eval()  # random_vit_t16's architecture
    with torch.no_grad():
        tokens = net.forward_features(torch.zeros(1, 3, 224, 224))
    assert (
        pvr_dims("random_vit_t16")
        == (tokens.shape[1], tokens.shape[2], 3, (14, 14))
        == (197, 192, 3, (14, 14))
    )
    assert pvr_dims("efficientnet_lite0")[:2] == (7 * 7, 1280)


def test_cache_bytes_are_frames_x_tokens_x_channels_x_bytes(tiny):
    proj = project_sizes(tiny)
    frames = (2 + 1) * 175  # (n_episodes + n_val_episodes) x max_steps of tests/config/tiny.yaml
    vit = frames * (197 * 192 * 2 + 192 * 4 + 3 * 197 * 2 + 8)  # tokens f16, global f32, attention f16, ids
    cnn = frames * (49 * 1280 * 2 + 1280 * 4 + 8)
    assert proj.per_pvr == {"random_vit_t16": vit, "efficientnet_lite0": cnn}
    assert proj.cache_bytes == vit + cnn and proj.largest_cache == "efficientnet_lite0"
    # the paper's one-task cache of a ViT-B/16 (25 demos x 175 steps): ~1.36 GB
    paper = copy.deepcopy(tiny) | {
        "pvrs": ["mae"],
        "demos": {**tiny["demos"], "n_episodes": 25, "n_val_episodes": 0},
    }
    assert pvr_dims("mae")[:3] == (197, 768, 12)
    assert project_sizes(paper).cache_bytes == 25 * 175 * (197 * 768 * 2 + 768 * 4 + 12 * 197 * 2 + 8)


def test_checkpoint_bytes_are_the_built_policys_parameters(tiny):
    from afa.policy import Policy
    from afa.policy.pooling import create_pooling

    net = Policy(create_pooling("afa", 192, (14, 14), head_dim=64), hidden=(32, 32, 32))
    assert policy_bytes(tiny, pvr_dims("random_vit_t16"), "afa") == 4 * sum(
        p.numel() for p in net.parameters()
    )


def test_failures_name_their_fix(tiny, tmp_path):
    weights = check_weights({**tiny, "pvrs": ["mae", "random_vit_t16"], "weights_dir": str(tmp_path)})
    assert not weights.ok and "missing in" in weights.detail and "mae" in weights.detail and "snakemake weights" in weights.fix
    cuda = check_cuda({**tiny, "train": {**tiny["train"], "device": "cuda"}})
    if not torch.cuda.is_available():
        assert not cuda.ok and "train ask for cuda" in cuda.detail and "GPU node" in cuda.fix
    huge = {**tiny, "demos": {**tiny["demos"], "n_episodes": 10**7}}
    disk = check_disk(huge, tmp_path)
    assert not disk.ok and "--directory" in disk.fix and "projected" in disk.detail
    memory = check_memory(tiny, {"train": 100, "demos": 2000})
    assert not memory.ok and "train asks 100 MB" in memory.detail and "max_mem_mb" in memory.fix
    assert check_memory(tiny, {"train": 4000}).ok


def test_weights_are_reported_pinned_by_the_manifest_or_the_lock(tmp_path):
    """PyPI weights are pinned by the manifest's sha256; the others by the weights lock, read through
    afa.pvr's read_lock (here with the lock in a temporary folder)."""
    import types

    import afa.pvr

    names = ["efficientnet_lite0", "mae", "dino"]
    lock = tmp_path / afa.pvr.LOCK_NAME
    api = types.SimpleNamespace(read_lock=afa.pvr.read_lock, lock_path=lambda manifest: lock)
    line = _locked(api, names)
    assert "manifest's sha256: efficientnet_lite0" in line and f"not yet in {lock}: mae, dino" in line
    lock.write_text(yaml.safe_dump({"mae": {"file": "mae.pth", "sha256": "0" * 64, "size": 1, "revision": None}}))
    line = _locked(api, names)
    assert f"not yet in {lock}: dino" in line and f"in {lock}: mae" in line
    assert _locked(api, []) == "nothing to lock"
    assert "manifest's sha256: efficientnet_lite0" in _locked(afa.pvr, ["efficientnet_lite0"])


def test_the_tiny_run_passes_on_cpu(tiny, tmp_path):
    checks = run_checks(tiny, "cpu", tmp_path, {"train": 4000})
    assert [c.name for c in checks] == ["python stack", "GL + frame", "CUDA", "weights", "disk", "memory"]
    assert all(c.ok for c in checks), "\n".join(c.line() for c in checks)


def test_the_command_exits_1_and_writes_its_report(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text((ROOT / "tests/config/tiny.yaml").read_text() + f"\nweights_dir: {tmp_path}\npvrs: [mae]\n")
    out = tmp_path / "report.txt"
    res = subprocess.run([sys.executable, "-m", "afa.doctor", "--configfile", str(cfg), "--device", "cpu",
                          "--no-render", "--directory", str(tmp_path), "--out", str(out)],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)  # fmt: skip
    assert res.returncode == 1, res.stderr[-3000:]
    assert "[FAIL] weights" in res.stdout and "fix: snakemake weights" in res.stdout
    assert out.read_text() == res.stdout and "4 of 5 checks passed" in res.stdout
