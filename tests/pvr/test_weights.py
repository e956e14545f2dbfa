"""Every entry loads a checkpoint written in its publisher's own key layout and gives identical outputs.

The checkpoints are written here, by hand, the way each publisher's code saves them (wrappers,
``module.`` prefixes, heads, decoders, queues), from an architecture whose weights were perturbed so
that they differ from anything the loader could build on its own.
"""

from __future__ import annotations

import argparse
import re
import warnings

import pytest
import torch
import yaml
from safetensors.torch import save_file

from afa.pvr import ChecksumError, MissingWeightsError, UnsafeCheckpointError, create_pvr
from afa.pvr.base import ScaledInput
from afa.pvr.weights import load_manifest, lock_state, name_sha256_prefix, read_state_dict, sha256_file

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


def _optimizer_state(kind: str = "sgd") -> dict:
    """A real optimizer's state_dict after one step (what training checkpoints carry)."""
    w = torch.nn.Parameter(torch.randn(4, 3))
    opt = (torch.optim.SGD([w], lr=0.03, momentum=0.9, weight_decay=1e-4) if kind == "sgd"
           else torch.optim.AdamW([w], lr=1.5e-4, betas=(0.9, 0.95), weight_decay=0.05))
    w.sum().backward()
    opt.step()
    return opt.state_dict()


def _mae_args(**kw) -> argparse.Namespace:
    """The argparse Namespace MAE-style trainers (MAE, VC-1, DINO, iBOT) save as ``args``."""
    return argparse.Namespace(batch_size=64, epochs=800, model="mae_vit_base_patch16", input_size=224,
                              mask_ratio=0.75, norm_pix_loss=True, weight_decay=0.05, lr=None, blr=1.5e-4,
                              output_dir="./output_dir", seed=0, **kw)


def publisher_checkpoint(name: str, sd: dict[str, torch.Tensor]):
    """(object to save, suffix) in the layout ``name``'s publisher uses."""
    r = torch.randn
    if name == "mae":
        return {"model": sd}, ".pth"
    if name == "vc1":  # MAE's misc.save_model (eai-vc trains VC-1 with it): model, optimizer, epoch, scaler, args
        return {"model": {**sd, "mask_token": r(1, 1, 768), "decoder_embed.weight": r(512, 768),
                          "decoder_pos_embed": r(1, 197, 512)}, "optimizer": _optimizer_state("adamw"),
                "epoch": 182, "scaler": {"scale": 65536.0, "growth_factor": 2.0, "backoff_factor": 0.5,
                                        "growth_interval": 2000, "_growth_tracker": 0},
                "args": _mae_args()}, ".pth"
    if name == "dino":  # main_dino.py save_dict: student, teacher (backbone + DINO head), optimizer, epoch, args
        return {"teacher": {**{f"backbone.{k}": v for k, v in sd.items()}, "head.mlp.0.weight": r(32, 768),
                            "head.mlp.0.bias": r(32), "head.last_layer.weight_g": r(64, 1)},
                "student": {f"module.backbone.{k}": v for k, v in list(sd.items())[:3]},
                "optimizer": _optimizer_state("adamw"), "epoch": 400, "args": _mae_args(arch="vit_base"),
                "dino_loss": {"center": r(1, 32)}}, ".pth"
    if name == "ibot":  # vitb_16_pt22k/checkpoint_student.pth: {'state_dict': student backbone}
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
    if name == "mocov2":  # main_moco.py save_checkpoint: {'epoch', 'arch', 'state_dict', 'optimizer'}
        q = {f"module.encoder_q.{k}": v for k, v in sd.items()}
        k_ = {f"module.encoder_k.{k}": v + 1 for k, v in sd.items()}
        head = {"module.encoder_q.fc.0.weight": r(2048, 2048), "module.encoder_q.fc.0.bias": r(2048),
                "module.encoder_q.fc.2.weight": r(128, 2048), "module.encoder_q.fc.2.bias": r(128)}
        return {"epoch": 800, "arch": "resnet50", "state_dict": {**q, **head, **k_, "module.queue": r(128, 16),
                "module.queue_ptr": torch.zeros(1, dtype=torch.long)}, "optimizer": _optimizer_state()}, ".pth.tar"
    if name == "densecl":  # tools/extract_backbone_weights.py
        return {"state_dict": sd, "author": "DenseCL"}, ".pth"
    if name == "swav":
        return {**{f"module.{k}": v for k, v in sd.items()}, "module.projection_head.0.weight": r(2048, 2048),
                "module.prototypes.weight": r(3000, 128)}, ".pth.tar"
    if name == "vicregl":
        return dict(sd), ".pth"
    if name == "vfs":  # mmcv save_checkpoint (meta from VFS's tools/train.py), optimizer dropped by publish_model
        return {"meta": {"env_info": "sys.platform: linux\nPython: 3.7.9\nPyTorch: 1.8.0", "seed": None,
                         "exp_name": "r50_nc_sgd_cos_100e_r5_1xNx2_k400.py", "mmaction_version": "0.12.0",
                         "config": "model = dict(type='SimSiamBaseTracker', ...)", "epoch": 100, "iter": 78100,
                         "mmcv_version": "1.3.0", "time": "Sat Apr  3 10:12:55 2021"},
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


def _entry_dict(name: str) -> dict:
    """The manifest entry of ``name`` as YAML-ready data (to write a test manifest around another file)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in vars(load_manifest()[name]).items() if k != "name"}


def _write(tmp_path, name, obj, suffix, sha="computed"):
    path = tmp_path / f"{name}_ckpt{suffix}"
    if suffix == ".safetensors":
        save_file(obj, str(path))
    else:
        torch.save(obj, path)
    entry = _entry_dict(name)
    digest = sha256_file(path)
    entry.update(file=path.name, sha256=digest if sha == "computed" else sha)
    manifest = tmp_path / f"manifest_{name}.yaml"
    manifest.write_text(yaml.safe_dump({name: entry}))
    return path, manifest, digest


# dino, dinov2, mocov2 and swav: rebuilt from the publishers' own key lists in test_key_lists.py
@pytest.mark.parametrize("name", [n for n in VITS + R50 if n not in ("dino", "dinov2", "mocov2", "swav")])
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


def test_dinov2_keeps_meta_518px_table_whole(shallow, tmp_path):
    sd = dict(shallow("dinov2").model.state_dict())
    sd["pos_embed"] = torch.randn(1, 1 + 37 * 37, 768)  # Meta's file is for 518 px
    _, manifest, _ = _write(tmp_path, "dinov2", {**sd, "mask_token": torch.zeros(1, 768)}, ".pth")
    pvr = create_pvr("dinov2", weights_dir=tmp_path, manifest=manifest)
    assert torch.equal(pvr.model.pos_embed, sd["pos_embed"]) and pvr.grid == (16, 16)


def test_first_load_records_the_lock_and_later_loads_verify_it(built, tmp_path):
    obj, suffix = publisher_checkpoint("vicregl", _perturbed_state(built("vicregl")))
    path, manifest, digest = _write(tmp_path, "vicregl", obj, suffix, sha=None)
    lock = tmp_path / "weights.lock.yaml"
    assert lock_state("vicregl", tmp_path, manifest) == "unlocked"
    with pytest.warns(UserWarning, match="first load, recorded sha256"):
        pvr = create_pvr("vicregl", weights_dir=tmp_path, manifest=manifest)
    assert pvr.weights_sha256 == digest
    assert yaml.safe_load(lock.read_text())["vicregl"] == {
        "file": path.name, "sha256": digest, "size": path.stat().st_size, "revision": None}
    assert lock_state("vicregl", tmp_path, manifest) == "locked"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a locked file loads without a word
        create_pvr("vicregl", weights_dir=tmp_path, manifest=manifest)
    torch.save({k: v + 1 for k, v in obj.items()}, path)  # a different file under the same name
    other = sha256_file(path)
    with pytest.raises(ChecksumError, match=rf"{path.name}.*locked {digest}.*found {other}.*delete the 'vicregl' entry"):
        create_pvr("vicregl", weights_dir=tmp_path, manifest=manifest)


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
    # the only checksums we could compute here are those of the PyPI packages' files
    assert [n for n, e in m.items() if e.sha256] == ["efficientnet_lite0", "efficientnet_lite1", "efficientnet_lite2"]
    for n in ("efficientnet_lite0", "efficientnet_lite1", "efficientnet_lite2"):
        assert m[n].sha256.startswith(name_sha256_prefix(m[n].file))  # the packages' names carry the prefix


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


def _clip_to_open_clip(sd: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """timm CLIP tower names -> OpenCLIP's own (open_clip VisionTransformer: conv1, class_embedding,
    positional_embedding, ln_pre, transformer.resblocks.N.{ln_1, attn.in_proj_*, attn.out_proj, ln_2,
    mlp.c_fc, mlp.c_proj}, ln_post, proj), written by hand, not with timm's converter."""
    out = {}
    for k, v in sd.items():
        if k == "cls_token":
            out["visual.class_embedding"] = v.reshape(-1)
            continue
        if k == "pos_embed":
            out["visual.positional_embedding"] = v[0]
            continue
        k = k.replace("patch_embed.proj", "conv1").replace("norm_pre", "ln_pre")
        k = re.sub(r"^norm\.", "ln_post.", k)
        k = re.sub(r"^blocks\.(\d+)\.", r"transformer.resblocks.\1.", k)
        k = k.replace(".norm1.", ".ln_1.").replace(".norm2.", ".ln_2.")
        k = k.replace(".attn.qkv.weight", ".attn.in_proj_weight").replace(".attn.qkv.bias", ".attn.in_proj_bias")
        k = k.replace(".attn.proj.", ".attn.out_proj.").replace(".mlp.fc1.", ".mlp.c_fc.").replace(".mlp.fc2.", ".mlp.c_proj.")
        out[f"visual.{k}"] = v
    return out


@pytest.mark.parametrize("suffix", [".safetensors", ".bin"])
def test_open_clip_visual_file_loads(suffix, shallow, image, tmp_path):
    """An OpenCLIP checkpoint (open_clip_model.safetensors / open_clip_pytorch_model.bin: the whole CLIP,
    image tower under ``visual.*`` with its 768 -> 512 ``visual.proj``, text tower beside it) loads strictly."""
    src = shallow("clip")
    sd = _perturbed_state(src)
    expected = src.encode(image)
    g = torch.Generator().manual_seed(5)
    obj = {**_clip_to_open_clip(sd), "visual.proj": torch.randn(768, 512, generator=g),
           "token_embedding.weight": torch.randn(64, 512, generator=g),
           "positional_embedding": torch.randn(77, 512, generator=g),
           "transformer.resblocks.0.attn.in_proj_weight": torch.randn(1536, 512, generator=g),
           "transformer.resblocks.0.ln_1.weight": torch.ones(512), "ln_final.weight": torch.ones(512),
           "ln_final.bias": torch.zeros(512), "text_projection": torch.randn(512, 512, generator=g),
           "logit_scale": torch.tensor(4.6052)}
    assert not any(k.startswith(("head.", "blocks.")) for k in obj)
    obj = {k: v.contiguous() for k, v in obj.items()}
    _, manifest, _ = _write(tmp_path, "clip", obj, suffix)
    got = create_pvr("clip", weights_dir=tmp_path, manifest=manifest).encode(image)
    assert torch.equal(got.tokens, expected.tokens) and torch.equal(got.global_feat, expected.global_feat)
    assert torch.equal(got.attention, expected.attention)


def test_python_objects_in_publishers_files_need_the_allowlist(built, shallow, tmp_path):
    """VC-1 / DINO training checkpoints hold an argparse Namespace: plain weights_only refuses them."""
    obj, suffix = publisher_checkpoint("vc1", _perturbed_state(shallow("vc1")))
    path = tmp_path / f"vc1{suffix}"
    torch.save(obj, path)
    with pytest.raises(Exception, match="Weights only load failed"):
        torch.load(path, weights_only=True)
    ckpt = read_state_dict(path)
    assert isinstance(ckpt["args"], argparse.Namespace) and ckpt["args"].mask_ratio == 0.75
    # numpy scalars (a best-accuracy entry) are plain data as well
    np = pytest.importorskip("numpy")
    torch.save({"state_dict": {"w": torch.ones(2)}, "best_acc1": np.float64(71.1)}, tmp_path / "np.pth")
    assert read_state_dict(tmp_path / "np.pth")["best_acc1"] == 71.1


def test_other_python_objects_are_refused_by_name(tmp_path):
    import datetime

    path = tmp_path / "odd.pth"
    torch.save({"state_dict": {"w": torch.ones(2)}, "saved": datetime.datetime(2021, 4, 3)}, path)
    with pytest.raises(UnsafeCheckpointError) as e:
        read_state_dict(path)
    msg = str(e.value)
    assert "datetime.datetime" in msg and str(path) in msg and "safetensors" in msg
    assert "weights_only=False" not in msg and "weights_only" not in msg.replace("weights_only=True", "")


def _named_by_own_sha(tmp_path, stem, obj, good=True):
    tmp = tmp_path / "tmp.pth"
    torch.save(obj, tmp)
    digest = sha256_file(tmp)
    prefix = digest[:8] if good else ("0" * 8 if not digest.startswith("0" * 8) else "1" * 8)
    path = tmp_path / f"{stem}-{prefix}.pth"
    tmp.rename(path)
    return path, digest


@pytest.mark.parametrize("good", [True, False])
def test_vfs_file_name_carries_its_sha256_prefix(good, built, image, tmp_path):
    obj, _ = publisher_checkpoint("vfs", _perturbed_state(built("vfs")))
    path, digest = _named_by_own_sha(tmp_path, "r50_nc_sgd_cos_100e_r5_1xNx2_k400", obj, good)
    entry = _entry_dict("vfs")
    entry.update(file=path.name, sha256=None)
    manifest = tmp_path / "m.yaml"
    manifest.write_text(yaml.safe_dump({"vfs": entry}))
    if good:
        with pytest.warns(UserWarning, match="first load, recorded"):
            assert create_pvr("vfs", weights_dir=tmp_path, manifest=manifest).weights_sha256 == digest
    else:
        with pytest.raises(ChecksumError, match=rf"says its sha256 starts with {path.stem[-8:]}, found {digest}"):
            create_pvr("vfs", weights_dir=tmp_path, manifest=manifest)


def test_fetch_refuses_a_download_whose_name_prefix_does_not_match(tmp_path):
    from afa.pvr import fetch_weights

    (tmp_path / "remote").mkdir()
    src, digest = _named_by_own_sha(tmp_path / "remote", "r50_k400", {"state_dict": {"w": torch.ones(3)}}, good=False)
    dest_dir = tmp_path / "weights"
    manifest = tmp_path / "m.yaml"
    manifest.write_text(yaml.safe_dump({"vfs": {"file": "vfs.pth", "url": src.as_uri(), "sha256": None}}))
    with pytest.raises(ChecksumError, match="says its sha256 starts with"):
        fetch_weights("vfs", dest_dir, manifest)
    assert list(dest_dir.iterdir()) == []


def test_manifest_links_densecl_vfs_and_the_ibot_22k_student():
    m = load_manifest()
    assert m["densecl"].url.startswith("https://huggingface.co/xinlongwang/DenseCL/resolve/main/densecl_r50_imagenet_200ep.pth")
    assert m["vfs"].url.startswith("https://github.com/xvjiarui/VFS/releases/download/")
    assert name_sha256_prefix(m["vfs"].url) == name_sha256_prefix(m["vfs"].file) == "d7ce3ad0"
    assert m["ibot"].url.endswith("/ibot/vitb_16_pt22k/checkpoint_student.pth")
    assert name_sha256_prefix("moco_v2_800ep_pretrain.pth.tar") is None and name_sha256_prefix("vit-b16.pth") is None
