"""Every entry loads a checkpoint written in its publisher's own key layout and gives identical outputs.

The checkpoints are written here, by hand, the way each publisher's code saves them (wrappers,
``module.`` prefixes, heads, decoders, queues), from an architecture whose weights were perturbed so
that they differ from anything the loader could build on its own.
"""

from __future__ import annotations

import dataclasses
import re

import pytest
import torch
import yaml
from safetensors.torch import save_file

from afa.pvr import ChecksumError, MissingWeightsError, create_pvr
from afa.pvr.base import ScaledInput
from afa.pvr.weights import load_manifest, sha256_file

R50 = ("mocov2", "densecl", "swav", "vicregl", "vfs", "vip", "r3m")
VITS = ("mae", "vc1", "dino", "ibot", "dinov2", "vit", "clip", "dinov3")


def _perturbed_state(pvr) -> dict[str, torch.Tensor]:
    net = pvr.model.net if isinstance(pvr.model, ScaledInput) else pvr.model
    g = torch.Generator().manual_seed(123)
    with torch.no_grad():
        for k, v in net.state_dict().items():
            if not v.is_floating_point():
                continue
            if k.endswith("running_var"):
                v.mul_(1.0 + torch.rand(v.shape, generator=g))
            else:
                v.add_(0.02 * torch.randn(v.shape, generator=g))
    return {k: v.clone().contiguous() for k, v in net.state_dict().items()}


def _mm_name(k: str) -> str:
    """torchvision ResNet name -> mmcv/mmaction2 ConvModule name (VFS)."""
    k = re.sub(r"downsample\.0\.", "downsample.conv.", k)
    k = re.sub(r"downsample\.1\.", "downsample.bn.", k)
    k = re.sub(r"(^|\.)conv(\d)\.", r"\1conv\2.conv.", k)
    return re.sub(r"(^|\.)bn(\d)\.", r"\1conv\2.bn.", k)


def publisher_checkpoint(name: str, sd: dict[str, torch.Tensor]):
    """(object to save, suffix) in the layout ``name``'s publisher uses."""
    r = torch.randn
    if name == "mae":
        return {"model": sd}, ".pth"
    if name == "vc1":
        return {"model": {**sd, "mask_token": r(1, 1, 768), "decoder_embed.weight": r(512, 768),
                          "decoder_pos_embed": r(1, 197, 512)}, "epoch": 182}, ".pth"
    if name == "dino":  # full training checkpoint, teacher = backbone + DINO head
        return {"teacher": {**{f"backbone.{k}": v for k, v in sd.items()}, "head.mlp.0.weight": r(32, 768),
                            "head.mlp.0.bias": r(32), "head.last_layer.weight_g": r(64, 1)},
                "student": {f"module.backbone.{k}": v for k, v in list(sd.items())[:3]}, "epoch": 400}, ".pth"
    if name == "ibot":  # checkpoint_teacher.pth
        return {"state_dict": {**sd, "masked_embed": r(768)}}, ".pth"
    if name == "dinov2":  # Meta's dinov2_vitb14_pretrain.pth: plain, with mask_token
        return {**sd, "mask_token": r(1, 768)}, ".pth"
    if name == "vit":  # timm hub safetensors with the 21k head
        # the hub file's head is 21843 x 768; a smaller one has the same keys and is dropped all the same
        return {**sd, "head.weight": r(64, 768), "head.bias": r(64)}, ".safetensors"
    if name == "clip":
        return {**sd, "head.weight": r(512, 768)}, ".safetensors"
    if name == "dinov3":
        return dict(sd), ".safetensors"
    if name == "mocov2":
        q = {f"module.encoder_q.{k}": v for k, v in sd.items()}
        k_ = {f"module.encoder_k.{k}": v + 1 for k, v in sd.items()}
        head = {"module.encoder_q.fc.0.weight": r(2048, 2048), "module.encoder_q.fc.0.bias": r(2048),
                "module.encoder_q.fc.2.weight": r(128, 2048), "module.encoder_q.fc.2.bias": r(128)}
        return {"epoch": 800, "arch": "resnet50", "state_dict": {**q, **head, **k_, "module.queue": r(128, 16),
                "module.queue_ptr": torch.zeros(1, dtype=torch.long)}, "optimizer": {"state": {}, "param_groups": []}}, ".pth.tar"
    if name == "densecl":
        return {"state_dict": sd}, ".pth"
    if name == "swav":
        return {**{f"module.{k}": v for k, v in sd.items()}, "module.projection_head.0.weight": r(2048, 2048),
                "module.prototypes.weight": r(3000, 128)}, ".pth.tar"
    if name == "vicregl":
        return dict(sd), ".pth"
    if name == "vfs":
        return {"meta": {"epoch": 100, "mmcv_version": "1.3.0"},
                "state_dict": {**{f"backbone.{_mm_name(k)}": v for k, v in sd.items()},
                               "img_head.fc.weight": r(8, 2048)}}, ".pth"
    if name == "vip":
        return {"vip": {**{f"module.convnet.{k}": v for k, v in sd.items()},
                        "module.convnet.fc.weight": r(1024, 2048), "module.convnet.fc.bias": r(1024)}}, ".pt"
    if name == "r3m":
        return {"r3m": {**{f"module.convnet.{k}": v for k, v in sd.items()},
                        "module.lang_enc.model.embeddings.word_embeddings.weight": r(10, 8),
                        "module.lang_rew.0.weight": r(8, 8)}}, ".pt"
    raise AssertionError(name)


def _write(tmp_path, name, obj, suffix, sha="computed"):
    path = tmp_path / f"{name}_ckpt{suffix}"
    if suffix == ".safetensors":
        save_file(obj, str(path))
    else:
        torch.save(obj, path)
    entry = {k: v for k, v in vars(load_manifest()[name]).items() if k != "name"}
    digest = sha256_file(path)
    entry.update(file=path.name, sha256=digest if sha == "computed" else sha)
    manifest = tmp_path / f"manifest_{name}.yaml"
    manifest.write_text(yaml.safe_dump({name: entry}))
    return path, manifest, digest


@pytest.fixture
def shallow(monkeypatch):
    """``shallow(name)``: make the entry build 2 blocks instead of 12 (ViT-B builds are slow on 2 cores).

    Key names, shapes, prefix tokens and the checkpoint filters are those of the full model; only the
    number of ``blocks.N`` entries differs. Returns the entry's PVR with random weights.
    """
    from afa.pvr import registry

    def fn(name):
        spec = registry.get_spec(name)
        spec = dataclasses.replace(spec, timm_kwargs={**spec.timm_kwargs, "depth": 2})
        monkeypatch.setitem(registry._REGISTRY, name, spec)
        return registry._wrap(spec, spec.build(), True, None)

    return fn


@pytest.mark.parametrize("name", VITS + R50)
def test_publisher_layout_loads_identically(name, built, shallow, image, tmp_path):
    src = shallow(name) if name in VITS else built(name)
    sd = _perturbed_state(src)
    expected = src.encode(image)
    obj, suffix = publisher_checkpoint(name, sd)
    path, manifest, digest = _write(tmp_path, name, obj, suffix)

    pvr = create_pvr(name, weights_dir=tmp_path, manifest=manifest)
    got = pvr.encode(image)
    assert not pvr.random_init and "(random init)" not in pvr.label
    assert pvr.weights_sha256 == digest
    assert torch.equal(got.global_feat, expected.global_feat)
    assert torch.equal(got.tokens, expected.tokens)
    assert (got.attention is None) == (expected.attention is None)
    if got.attention is not None:
        assert torch.equal(got.attention, expected.attention)
    # the weights really came from the file, not from the seeded initialisation
    if name in ("vip", "mocov2"):
        assert not torch.equal(create_pvr(name, pretrained=False).encode(image).global_feat, got.global_feat)


def test_dinov2_518px_pos_embed_is_resampled_to_16x16(shallow, tmp_path):
    sd = dict(shallow("dinov2").model.state_dict())
    sd["pos_embed"] = torch.randn(1, 1 + 37 * 37, 768)  # Meta's file is for 518 px
    _, manifest, _ = _write(tmp_path, "dinov2", {**sd, "mask_token": torch.zeros(1, 768)}, ".pth")
    pvr = create_pvr("dinov2", weights_dir=tmp_path, manifest=manifest)
    assert pvr.model.pos_embed.shape == (1, 257, 768) and pvr.grid == (16, 16)


def test_unknown_sha_is_computed_recorded_and_warned(built, tmp_path):
    obj, suffix = publisher_checkpoint("vicregl", _perturbed_state(built("vicregl")))
    path, manifest, digest = _write(tmp_path, "vicregl", obj, suffix, sha=None)
    with pytest.warns(UserWarning, match="no sha256"):
        pvr = create_pvr("vicregl", weights_dir=tmp_path, manifest=manifest)
    assert pvr.weights_sha256 == digest


def test_corrupt_file_is_refused_with_both_checksums(built, tmp_path):
    obj, suffix = publisher_checkpoint("vicregl", _perturbed_state(built("vicregl")))
    path, manifest, digest = _write(tmp_path, "vicregl", obj, suffix)
    expected = digest
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # truncated download
    found = sha256_file(path)
    with pytest.raises(ChecksumError) as e:
        create_pvr("vicregl", weights_dir=tmp_path, manifest=manifest)
    assert expected in str(e.value) and found in str(e.value)


def test_missing_file_raises_before_building(tmp_path, monkeypatch):
    from afa.pvr.registry import PVRSpec

    def no_build(self):
        raise AssertionError("built before checking the weight file")

    monkeypatch.setattr(PVRSpec, "build", no_build)
    with pytest.raises(MissingWeightsError) as e:
        create_pvr("mocov2", weights_dir=tmp_path / "w")
    msg = str(e.value)
    assert "moco_v2_800ep_pretrain.pth.tar" in msg  # the file
    assert "dl.fbaipublicfiles.com/moco" in msg  # where it comes from
    assert str(tmp_path / "w" / "moco_v2_800ep_pretrain.pth.tar") in msg  # where to put it


def test_wrong_architecture_is_refused(built, tmp_path):
    sd = _perturbed_state(built("vicregl"))
    sd.pop("layer4.2.conv3.weight")
    _, manifest, _ = _write(tmp_path, "vicregl", sd, ".pth")
    with pytest.raises(RuntimeError, match="missing"):
        create_pvr("vicregl", weights_dir=tmp_path, manifest=manifest)


def test_manifest_lists_every_pretrained_entry_without_invented_checksums():
    from afa.pvr import get_spec, list_pvrs

    m = load_manifest()
    for name in list_pvrs():
        if not get_spec(name).random_init:
            assert name in m, name
            assert m[name].url or m[name].package or m[name].source
    # the only checksum we could compute here is the PyPI package's file
    assert [n for n, e in m.items() if e.sha256] == ["efficientnet_lite0"]


def test_fetch_verifies_before_renaming(tmp_path):
    """Download path (a file:// URL stands in for the network): verified file renamed into place."""
    from afa.pvr import fetch_weights

    src = tmp_path / "remote.pth"
    torch.save({"w": torch.ones(3)}, src)
    good = sha256_file(src)
    dest_dir = tmp_path / "weights"
    for sha, ok in (("0" * 64, False), (good, True)):
        entry = {"file": "vicregl.pth", "url": src.as_uri(), "sha256": sha}
        manifest = tmp_path / "m.yaml"
        manifest.write_text(yaml.safe_dump({"vicregl": entry}))
        if ok:
            assert fetch_weights("vicregl", dest_dir, manifest) == dest_dir / "vicregl.pth"
            assert sha256_file(dest_dir / "vicregl.pth") == good
        else:
            with pytest.raises(ChecksumError):
                fetch_weights("vicregl", dest_dir, manifest)
            assert list(dest_dir.iterdir()) == []  # nothing left that a rerun would trust


def test_failed_download_names_source_and_destination(tmp_path):
    from afa.pvr import MissingWeightsError, fetch_weights

    url = (tmp_path / "nowhere" / "vicregl.pth").as_uri()  # unreachable, like any URL on an offline machine
    manifest = tmp_path / "m.yaml"
    manifest.write_text(yaml.safe_dump({"vicregl": {"file": "vicregl.pth", "url": url, "sha256": None}}))
    dest_dir = tmp_path / "weights"
    with pytest.raises(MissingWeightsError, match=r"could not download .*place it at .*vicregl\.pth"):
        fetch_weights("vicregl", dest_dir, manifest)
    assert list(dest_dir.iterdir()) == []
