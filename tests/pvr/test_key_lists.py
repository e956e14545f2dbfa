"""Checkpoints rebuilt from the publishers' own key lists (``fixtures/<list>.keys.txt``, written by
``fixtures/make_key_lists.py`` from each publisher's model class) load through the real loader, strictly.

Random values, the publisher's wrapping (``model``, ``state_dict``, ``module.``, mmcv's ``meta``). The
ViTs keep blocks 0 and 1 of the list (the ``shallow`` build has 2 blocks): every other key, name and
shape, is the publisher's. Then every tensor of the built model must be one of the file's: by name
where the layout keeps timm's / torchvision's names (after the wrapper prefix, and mmcv's ConvModule
names for VFS, renamed here independently of the key map), by value where timm's filter converts the
layout (OpenCLIP's ``visual.*``, Meta's DINOv3): random values make each tensor's bytes unique.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch
import yaml
from safetensors.torch import save_file

from afa.pvr import create_pvr
from afa.pvr.weights import load_manifest, sha256_file

FIXTURES = Path(__file__).parent / "fixtures"
# list -> (PVR, key prefix of the backbone in the file or None: names converted, compare by value, wrap)
LISTS = {
    "dino": ("dino", "", lambda sd: sd),
    "dinov2": ("dinov2", "", lambda sd: sd),
    "mae": ("mae", "", lambda sd: {"model": sd, "epoch": 1599}),
    "vc1": ("vc1", "", lambda sd: {"model": sd}),
    "ibot": ("ibot", "", lambda sd: {"state_dict": sd}),
    "vit": ("vit", "", lambda sd: sd),
    "clip": ("clip", "", lambda sd: sd),
    "clip_openclip": ("clip", None, lambda sd: sd),
    "dinov3": ("dinov3", None, lambda sd: sd),
    "mocov2": ("mocov2", "module.encoder_q.", lambda sd: {"epoch": 800, "arch": "resnet50", "state_dict": sd}),
    "swav": ("swav", "module.", lambda sd: sd),
    "densecl": ("densecl", "", lambda sd: {"state_dict": sd, "author": "DenseCL"}),
    "vicregl": ("vicregl", "", lambda sd: sd),
    "vfs": ("vfs", "backbone.", lambda sd: {"meta": {"epoch": 100}, "state_dict": sd}),
    "vip": ("vip", "module.convnet.", lambda sd: {"vip": sd}),
    "r3m": ("r3m", "module.convnet.", lambda sd: {"r3m": sd}),
}
_BLOCK = re.compile(r"(?:^|\.)(?:blocks|resblocks)\.(\d+)\.")


def key_list(name: str) -> dict[str, tuple[int, ...]]:
    out = {}
    for line in (FIXTURES / f"{name}.keys.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            key, shape = line.split("\t")
            out[key] = tuple(int(s) for s in shape.split(",") if s)
    return out


def publisher_commit(name: str) -> str:
    return next(line for line in (FIXTURES / f"{name}.keys.txt").read_text().splitlines()
                if line.startswith("# publisher: "))


def _tensor(key: str, shape: tuple[int, ...], g: torch.Generator, zero: tuple[str, ...]) -> torch.Tensor:
    if key.endswith("num_batches_tracked") or key.endswith("queue_ptr"):
        return torch.zeros(shape, dtype=torch.long)
    if key.endswith("running_var"):
        return torch.rand(shape, generator=g) + 0.5
    if any(re.search(p, key) for p in zero):  # the manifest says the publisher's file holds zeros there
        return torch.zeros(shape)
    return torch.randn(shape, generator=g)


def _mm_name(key: str) -> str:
    """mmcv ConvModule names -> torchvision's (``conv1.conv`` -> ``conv1``, ``conv1.bn`` -> ``bn1``, ...)."""
    key = re.sub(r"downsample\.conv\.", "downsample.0.", key)
    key = re.sub(r"downsample\.bn\.", "downsample.1.", key)
    return re.sub(r"conv(\d)\.(conv|bn)\.", lambda m: f"{'conv' if m[2] == 'conv' else 'bn'}{m[1]}.", key)


def test_every_publisher_list_is_tested_and_has_its_commit():
    lists = {p.name.removesuffix(".keys.txt") for p in FIXTURES.glob("*.keys.txt")}
    assert lists == set(LISTS)
    for name in lists:
        line = publisher_commit(name)
        assert re.search(r"@ [0-9a-f]{40}$", line) or line.startswith("# publisher: timm "), line


@pytest.mark.parametrize("name", sorted(LISTS))
def test_publisher_key_list_loads_strictly(name, shallow, tmp_path):
    pvr_name, prefix, wrap = LISTS[name]
    keys = key_list(name)
    if any(_BLOCK.search(k) for k in keys):
        shallow(pvr_name)  # 2 blocks
        keys = {k: s for k, s in keys.items() if not (m := _BLOCK.search(k)) or int(m[1]) < 2}
    entry = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(load_manifest()[pvr_name]).items()
             if k != "name"}
    g = torch.Generator().manual_seed(0)
    sd = {k: _tensor(k, s, g, tuple(entry.get("drop_zero") or ())) for k, s in keys.items()}
    path = tmp_path / f"{name}.pth"
    if str(entry["file"]).endswith(".safetensors"):
        path = path.with_suffix(".safetensors")
        save_file({k: v.contiguous() for k, v in wrap(sd).items()}, path)
    else:
        torch.save(wrap(sd), path)
    entry.update(file=path.name, sha256=sha256_file(path))
    manifest = tmp_path / "manifest.yaml"
    manifest.write_text(yaml.safe_dump({pvr_name: entry}))

    net = create_pvr(pvr_name, weights_dir=tmp_path, manifest=manifest).model  # strict: raises on leftovers
    loaded = net.state_dict()
    if all(k.startswith("net.") for k in loaded):  # R3M / VIP: the ResNet inside their input step
        loaded = {k.removeprefix("net."): v for k, v in loaded.items()}
    if prefix is None:  # converted names: each model tensor's values are one of the file's tensors'
        file_bytes = {v.float().flatten().numpy().tobytes() for v in sd.values()}
        file_bytes |= {v.float().T.flatten().numpy().tobytes() for v in sd.values() if v.ndim == 2}
        placed = [k for k, v in loaded.items() if v.float().flatten().numpy().tobytes() in file_bytes]
    else:
        backbone = {k[len(prefix):]: v for k, v in sd.items() if k.startswith(prefix)}
        if name == "vfs":
            backbone = {_mm_name(k): v for k, v in backbone.items()}
        placed = [k for k, v in loaded.items() if k in backbone and torch.equal(v, backbone[k])]
    assert len(placed) == len(loaded), sorted(set(loaded) - set(placed))[:5]  # every tensor from the file, as is
