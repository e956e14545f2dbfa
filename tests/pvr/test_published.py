"""Checkpoints exactly as published: DINOv2's positions, EfficientNet-Lite's normalisation, numpy scalars,
pre-1.6 files, the drop list, the lock's revisions, R3M's text. Small random tensors only."""

from __future__ import annotations

import argparse
import math
import zipfile

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from afa.pvr import get_spec
from afa.pvr.checkpoint import UnsafeCheckpointError, read_state_dict
from afa.pvr.dinov2 import interpolate_pos_encoding
from afa.pvr.keymaps import KeyMapError, Mapped, check_drops, map_moco, map_timm_vit
from afa.pvr.lock import hf_revision, pinned_url
from afa.pvr.weights import load_manifest


class _DinoV2Reference(nn.Module):
    """DINOv2's ``interpolate_pos_encoding`` (facebookresearch/dinov2 b8931f7,
    dinov2/models/vision_transformer.py), written out line by line with its own names."""

    def __init__(self, pos_embed, patch_size=14, interpolate_offset=0.1, interpolate_antialias=False):
        super().__init__()
        self.pos_embed = nn.Parameter(pos_embed)
        self.patch_size = patch_size
        self.interpolate_offset = interpolate_offset
        self.interpolate_antialias = interpolate_antialias

    def interpolate_pos_encoding(self, x, w, h):
        previous_dtype = x.dtype
        npatch = x.shape[1] - 1
        N = self.pos_embed.shape[1] - 1
        if npatch == N and w == h:
            return self.pos_embed
        pos_embed = self.pos_embed.float()
        class_pos_embed = pos_embed[:, 0]
        patch_pos_embed = pos_embed[:, 1:]
        dim = x.shape[-1]
        w0 = w // self.patch_size
        h0 = h // self.patch_size
        M = int(math.sqrt(N))
        assert N == M * M
        kwargs = {}
        if self.interpolate_offset:
            sx = float(w0 + self.interpolate_offset) / M
            sy = float(h0 + self.interpolate_offset) / M
            kwargs["scale_factor"] = (sx, sy)
        else:
            kwargs["size"] = (w0, h0)
        patch_pos_embed = nn.functional.interpolate(
            patch_pos_embed.reshape(1, M, M, dim).permute(0, 3, 1, 2),
            mode="bicubic",
            antialias=self.interpolate_antialias,
            **kwargs,
        )
        assert (w0, h0) == patch_pos_embed.shape[-2:]
        patch_pos_embed = patch_pos_embed.permute(0, 2, 3, 1).view(1, -1, dim)
        return torch.cat((class_pos_embed.unsqueeze(0), patch_pos_embed), dim=1).to(previous_dtype)


@pytest.mark.parametrize("pixels", [(224, 224), (518, 518), (280, 196)])
def test_dinov2_positions_equal_dinov2s_interpolate_pos_encoding(pixels):
    g = torch.Generator().manual_seed(0)
    table = torch.randn(1, 1 + 37 * 37, 32, generator=g)
    H, W = pixels
    ref = _DinoV2Reference(table)
    x = torch.zeros(1, 1 + (H // 14) * (W // 14), 32)  # DINOv2 unpacks (B, nc, w, h): w = rows
    expected = ref.interpolate_pos_encoding(x, H, W)
    got = interpolate_pos_encoding(table, (H // 14, W // 14))
    assert got.shape == expected.shape
    assert torch.allclose(got, expected, atol=1e-6, rtol=0)
    if pixels == (224, 224):  # timm's one-off resize (antialiased, exact size) is not the same table
        timm_like = F.interpolate(table[:, 1:].reshape(1, 37, 37, 32).permute(0, 3, 1, 2), size=(16, 16),
                                  mode="bicubic", antialias=True)
        assert not torch.allclose(timm_like.permute(0, 2, 3, 1).reshape(1, -1, 32), got[:, 1:], atol=1e-3)


def test_dinov2_forward_adds_the_interpolated_table(shallow, image):
    pvr = shallow("dinov2")
    net = pvr.model
    assert net.pos_embed.shape == (1, 1 + 37 * 37, 768)
    x = pvr.preprocess(image)
    with torch.no_grad():
        tokens = net.patch_embed(x)
        expected = torch.cat([net.cls_token, tokens], 1) + _DinoV2Reference(net.pos_embed.data).interpolate_pos_encoding(
            torch.cat([net.cls_token, tokens], 1), 224, 224)
        assert torch.allclose(net._pos_embed(tokens), expected, atol=1e-6)


def test_efficientnet_lite_normalises_as_the_tf_weights_and_the_manifest_says():
    m = load_manifest()
    for k in (0, 1, 2):
        spec, entry = get_spec(f"efficientnet_lite{k}"), m[f"efficientnet_lite{k}"]
        assert spec.prep.mean == spec.prep.std == (0.5, 0.5, 0.5)
        assert list(spec.prep.mean) == entry.normalisation["mean"] and list(spec.prep.std) == entry.normalisation["std"]
        assert "efficientnet_lite_builder" in entry.normalisation["source"]


def _rename_in_pickle(data: bytes) -> bytes:
    # protocol-2 GLOBAL opcodes name module and attribute as newline-ended text: numpy 2's name -> numpy 1's
    assert b"numpy._core.multiarray\nscalar" in data
    return data.replace(b"numpy._core.multiarray\nscalar", b"numpy.core.multiarray\nscalar")


def _checkpoint():
    return {"model": {"w": torch.arange(3.0)}, "args": argparse.Namespace(lr=0.1), "best_acc": np.float64(76.5)}


def test_numpy1_scalar_name_is_allowed_in_a_zip_checkpoint(tmp_path):
    torch.save(_checkpoint(), tmp_path / "new.pth")
    old = tmp_path / "numpy1.pth"
    with zipfile.ZipFile(tmp_path / "new.pth") as zin, zipfile.ZipFile(old, "w", zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            zout.writestr(info, _rename_in_pickle(data) if info.filename.endswith("data.pkl") else data)
    ckpt = read_state_dict(old)
    assert ckpt["best_acc"] == 76.5 and ckpt["args"].lr == 0.1 and torch.equal(ckpt["model"]["w"], torch.arange(3.0))


@pytest.mark.parametrize("numpy1", [False, True])
def test_pre_1_6_checkpoint_loads_through_the_safe_path(numpy1, tmp_path):
    path = tmp_path / "legacy.pth"
    torch.save(_checkpoint(), path, _use_new_zipfile_serialization=False)
    if numpy1:
        path.write_bytes(_rename_in_pickle(path.read_bytes()))
    ckpt = read_state_dict(path)
    assert ckpt["best_acc"] == 76.5 and ckpt["args"].lr == 0.1


def test_pre_1_6_checkpoint_with_code_is_refused_by_type(tmp_path):
    path = tmp_path / "legacy.pth"
    torch.save({"w": torch.ones(1), "opt": torch.optim.SGD}, path, _use_new_zipfile_serialization=False)
    with pytest.raises(UnsafeCheckpointError, match=r"torch\.optim\.sgd\.SGD"):
        read_state_dict(path)


def test_a_key_dropped_without_a_manifest_pattern_stops_the_load():
    sd = {"state_dict": {"module.encoder_q.conv1.weight": torch.ones(1), "module.encoder_q.layer5.weight": torch.ones(1),
                         "module.encoder_k.conv1.weight": torch.ones(1), "module.queue": torch.ones(1)}}
    mapped = map_moco(sd, nn.Identity())
    assert set(mapped.dropped) == {"module.encoder_k.conv1.weight", "module.queue"}
    check_drops(mapped, "mocov2", load_manifest()["mocov2"].drop)  # listed: fine
    with pytest.raises(KeyMapError, match=r"module\.queue"):
        check_drops(mapped, "mocov2", (r"^module\.encoder_k\.",))


def test_dinov3_qkv_bias_is_dropped_only_when_zero():
    import timm

    model = timm.create_model("vit_base_patch16_dinov3", pretrained=False, num_classes=0, img_size=224, depth=1,
                              embed_dim=64, num_heads=2)
    entry = load_manifest()["dinov3"]
    meta = {"cls_token": torch.zeros(1, 1, 64), "storage_tokens": torch.zeros(1, 4, 64),
            "mask_token": torch.zeros(1, 64), "rope_embed.periods": torch.ones(8),
            "blocks.0.attn.qkv.bias": torch.zeros(192), "blocks.0.attn.qkv.bias_mask": torch.ones(192)}
    check_drops(map_timm_vit(meta, model), "dinov3", entry.drop, entry.drop_zero)
    meta["blocks.0.attn.qkv.bias"] = torch.randn(192)
    with pytest.raises(KeyMapError, match=r"blocks\.0\.attn\.qkv\.bias"):
        check_drops(map_timm_vit(meta, model), "dinov3", entry.drop, entry.drop_zero)
    mask = torch.ones(192)
    mask[64:128] = 0  # DINOv3 masks the k third: a non-zero k bias never reaches the network
    meta.update({"blocks.0.attn.qkv.bias": torch.cat([torch.zeros(64), torch.randn(64), torch.zeros(64)]),
                 "blocks.0.attn.qkv.bias_mask": mask})
    check_drops(map_timm_vit(meta, model), "dinov3", entry.drop, entry.drop_zero)


def test_every_manifest_entry_lists_its_drops():
    for name, entry in load_manifest().items():
        assert isinstance(entry.drop, tuple), name
    assert Mapped({"a": 1}, {"b": 2}).dropped == {"b": 2}


def test_hugging_face_urls_pin_to_the_locked_commit():
    m = load_manifest()
    hf = [e for e in m.values() if e.url and "huggingface.co" in e.url]
    assert {e.name for e in hf} == {"vit", "clip", "dinov3", "densecl"}
    commit = "0123456789abcdef0123456789abcdef01234567"
    for e in hf:
        assert hf_revision(e.url) == "main"
        assert pinned_url(e.url, commit) == e.url.replace("/resolve/main/", f"/resolve/{commit}/")
    assert pinned_url(m["mae"].url, commit) == m["mae"].url and hf_revision(m["mae"].url) is None


def test_r3m_text_says_its_forward_never_resizes():
    import afa.pvr.zoo as zoo

    ref = get_spec("r3m").prep.reference
    assert "never resizes" in ref and "never resizes" in zoo.__doc__
    assert "R3M forward(): Resize(256)" not in ref
