"""Checkpoints rebuilt from the publishers' own key lists (``fixtures/<pvr>.keys.txt``, written by
``fixtures/make_key_lists.py`` from each publisher's model class) load through the real loader, strictly.

Random values, the publisher's wrapping (``state_dict``, ``module.``). The ViTs keep blocks 0 and 1 of
the list (the ``shallow`` build has 2 blocks): every other key, name and shape, is the publisher's.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch
import yaml

from afa.pvr import create_pvr
from afa.pvr.weights import load_manifest, sha256_file

FIXTURES = Path(__file__).parent / "fixtures"
PREFIX = {"dino": "", "dinov2": "", "mocov2": "module.encoder_q.", "swav": "module."}  # backbone key prefix


def key_list(name: str) -> dict[str, tuple[int, ...]]:
    out = {}
    for line in (FIXTURES / f"{name}.keys.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            key, shape = line.split("\t")
            out[key] = tuple(int(s) for s in shape.split(",") if s)
    return out


def _tensor(key: str, shape: tuple[int, ...], g: torch.Generator) -> torch.Tensor:
    if key.endswith("num_batches_tracked") or key.endswith("queue_ptr"):
        return torch.zeros(shape, dtype=torch.long)
    if key.endswith("running_var"):
        return torch.rand(shape, generator=g) + 0.5
    return torch.randn(shape, generator=g)


@pytest.mark.parametrize("name", sorted(PREFIX))
def test_publisher_key_list_loads_strictly(name, shallow, tmp_path):
    keys = key_list(name)
    vit = name.startswith("dino")
    if vit:
        shallow(name)  # 2 blocks
        keys = {k: s for k, s in keys.items() if not (m := re.match(r"blocks\.(\d+)\.", k)) or int(m[1]) < 2}
    g = torch.Generator().manual_seed(0)
    sd = {k: _tensor(k, s, g) for k, s in keys.items()}
    obj = {"epoch": 800, "arch": "resnet50", "state_dict": sd} if name == "mocov2" else sd
    path = tmp_path / f"{name}.pth"
    torch.save(obj, path)
    entry = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(load_manifest()[name]).items() if k != "name"}
    entry.update(file=path.name, sha256=sha256_file(path))
    manifest = tmp_path / "manifest.yaml"
    manifest.write_text(yaml.safe_dump({name: entry}))

    pvr = create_pvr(name, weights_dir=tmp_path, manifest=manifest)  # strict: raises on any leftover key
    net = pvr.model
    loaded = net.state_dict()
    backbone = {k[len(PREFIX[name]) :]: v for k, v in sd.items() if k.startswith(PREFIX[name])}
    placed = [k for k, v in loaded.items() if k in backbone and torch.equal(v, backbone[k])]
    assert len(placed) == len(loaded), sorted(set(loaded) - set(placed))[:5]  # every tensor from the file, as is
