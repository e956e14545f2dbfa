"""Feature cache: round trip against direct encoding, layout, attrs, and no trusted file after a kill."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import torch

from afa.io.common import ArtifactError
from afa.io.demos import demos_sha
from afa.io.features import load_features, parse_grid, read_header
from afa.pvr import create_pvr, list_pvrs, zoo_table_markdown
from afa.pvr.features import extract_features, write_features


def make_demos(path, n=5, size=224, seed=0):
    rng = np.random.default_rng(seed)
    with h5py.File(path, "w") as f:
        f.create_dataset("images", data=rng.integers(0, 256, (n, size, size, 3), dtype=np.uint8),
                         chunks=(1, size, size, 3), compression="gzip")
        f.create_dataset("episode", data=np.repeat(np.arange(2), [3, n - 3]).astype(np.int32))
        f.create_dataset("step", data=np.array([0, 1, 2] + list(range(n - 3)), dtype=np.int32))
        f.attrs["task"] = "button-press-wall-v3"
        f.attrs["camera"] = "corner"
        f.attrs["image_size"] = size
        f.attrs["config"] = json.dumps({"n_episodes": 2})
    return path


@pytest.mark.parametrize("name", ["random_vit_t16", "efficientnet_lite0"])
def test_round_trip(name, tmp_path):
    demos = make_demos(tmp_path / "demos.h5", size=96)
    out = extract_features(name, demos, tmp_path / name / "task.h5", batch_size=2, device="cpu", progress=False)
    fs = load_features(out)
    pvr = create_pvr(name)
    with h5py.File(demos) as f:
        images = f["images"][:]
        ref = pvr.encode(torch.from_numpy(images))
        assert fs.attrs["demos_sha"] == demos_sha(f.attrs)
    n, L, C = 5, pvr.num_tokens, pvr.embed_dim
    assert fs.global_feat.dtype == np.float32 and fs.global_feat.shape == (n, C)
    assert fs.tokens.dtype == np.float16 and fs.tokens.shape == (n, L, C)
    np.testing.assert_allclose(fs.global_feat, ref.global_feat.numpy(), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(fs.tokens.astype(np.float32), ref.tokens.half().float().numpy(), rtol=1e-2, atol=1e-3)
    np.testing.assert_array_equal(fs.episode, [0, 0, 0, 1, 1])
    np.testing.assert_array_equal(fs.step, [0, 1, 2, 0, 1])
    a = fs.attrs
    assert a["task"] == "button-press-wall-v3" and a["camera"] == "corner" and a["image_size"] == 96
    assert a["pvr"] == name and a["label"] == pvr.label and a["random_init"] == pvr.random_init
    assert fs.grid == pvr.grid and a["embed_dim"] == C and a["num_prefix_tokens"] == pvr.num_prefix_tokens
    assert a["weights_sha256"] == pvr.weights_sha256 and a["preprocessing"] == pvr.preprocessing
    if pvr.has_attention:
        assert fs.attention.dtype == np.float16 and fs.attention.shape == (n, pvr.num_heads, L)
        np.testing.assert_allclose(fs.attention.astype(np.float32), ref.attention.numpy(), atol=1e-3)
    else:
        assert fs.attention is None
    with h5py.File(out) as f:
        assert f["tokens"].chunks == (1, L, C)
    light = load_features(out, tokens=False)
    assert light.tokens is None
    np.testing.assert_array_equal(light.global_feat, fs.global_feat)
    head = read_header(out)
    assert head.n_frames == n and head.embed_dim == C and head.num_tokens == L and head.has_tokens
    assert head.has_attention == pvr.has_attention and head.grid == pvr.grid
    assert head.attrs["demos_sha"] == fs.attrs["demos_sha"] and head.attrs["camera"] == "corner"


def test_analysis_frames_source_uses_rollout_as_episode(tmp_path):
    """The analysis frames have ``rollout``, not ``episode``: the cache's episode index is the rollout."""
    pvr = create_pvr("random_resnet50")
    src = tmp_path / "frames.h5"
    rng = np.random.default_rng(1)
    with h5py.File(src, "w") as f:
        f["images"] = rng.integers(0, 256, (4, 32, 32, 3), dtype=np.uint8)
        f["rollout"] = np.array([0, 0, 1, 1], np.int32)
        f["step"] = np.array([0, 5, 0, 5], np.int32)
        f.attrs.update(task="drawer-open-v3", camera="corner", image_size=32)
    out = write_features(pvr, src, tmp_path / "feat.h5", batch_size=3, progress=False, source_rule="analysis_frames")
    fs = load_features(out)
    np.testing.assert_array_equal(fs.episode, [0, 0, 1, 1])
    np.testing.assert_array_equal(fs.step, [0, 5, 0, 5])
    assert fs.attrs["task"] == "drawer-open-v3" and fs.attrs["image_size"] == 32 and fs.attention is None


def test_missing_or_broken_source_names_its_rule(tmp_path):
    with pytest.raises(FileNotFoundError, match="analysis_frames"):
        extract_features("random_resnet50", tmp_path / "none.h5", tmp_path / "x.h5", progress=False,
                         source_rule="analysis_frames")
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 40)
    with pytest.raises(ArtifactError, match="rule `demos`"):
        extract_features("random_resnet50", bad, tmp_path / "x.h5", progress=False)
    assert not (tmp_path / "x.h5").exists()


def test_images_of_the_wrong_layout_are_refused(tmp_path):
    src = tmp_path / "gray.h5"
    with h5py.File(src, "w") as f:
        f["images"] = np.zeros((2, 16, 16), np.uint8)
    with pytest.raises(ArtifactError, match="uint8"):
        write_features(create_pvr("random_resnet50"), src, tmp_path / "x.h5", progress=False)
    assert not (tmp_path / "x.h5").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["gray.h5"]


def test_reading_a_file_that_is_not_a_cache_names_it(tmp_path):
    demos = make_demos(tmp_path / "demos.h5", n=3, size=16)
    with pytest.raises(ArtifactError, match=r"demos\.h5.*global"):
        load_features(demos)


def test_parse_grid():
    assert parse_grid(np.array([14, 14])) == (14, 14)
    assert parse_grid([7, 5]) == (7, 5)
    assert parse_grid(np.array([0, 0])) is None and parse_grid(None) is None and parse_grid([]) is None


def test_killed_extraction_leaves_no_file(tmp_path, monkeypatch):
    from afa.pvr.base import PVR

    demos = make_demos(tmp_path / "demos.h5", n=6, size=32)
    calls = {"n": 0}
    encode = PVR.encode

    def dies(self, images):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # as a kill would, half-way through
        return encode(self, images)

    monkeypatch.setattr(PVR, "encode", dies)
    out = tmp_path / "f" / "task.h5"
    with pytest.raises(KeyboardInterrupt):
        extract_features("random_resnet50", demos, out, batch_size=2, device="cpu", progress=False)
    assert not out.exists() and list(out.parent.iterdir()) == []


def test_missing_weights_fail_before_reading_demos(tmp_path):
    from afa.pvr import MissingWeightsError

    demos = make_demos(tmp_path / "demos.h5", n=3, size=16)
    with pytest.raises(MissingWeightsError):
        extract_features("dino", demos, tmp_path / "x.h5", weights_dir=tmp_path, progress=False)
    assert not (tmp_path / "x.h5").exists()


def test_pvr_table_lists_the_zoo(tmp_path):
    md = zoo_table_markdown(weights_dir=tmp_path)
    for name in list_pvrs():
        assert f"`{name}`" in md
    assert "DINOv2 ViT-B/14" in md and "random init" in md and md.count("\n") == len(list_pvrs()) + 2
