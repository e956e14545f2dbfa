"""PVR registry: ``register_pvr``, ``get_spec``, ``list_pvrs``, ``create_pvr``.

An entry (``PVRSpec``) says how to build the architecture with timm, how to map its publisher's
checkpoint keys, its preprocessing, and what it is (label, objective, data, source, licence) for
Table I. The entries themselves live in ``afa.pvr.zoo``.
"""

from __future__ import annotations

import logging
import os

import torch
from torch import nn

from afa.io.common import display_label
from afa.pvr import weights as W
from afa.pvr.base import CNNPVR, PVR, ScaledInput, ViTPVR
from afa.pvr.spec import _REGISTRY, PVRSpec, register_pvr

log = logging.getLogger(__name__)

__all__ = ["PVRSpec", "register_pvr", "get_spec", "list_pvrs", "create_pvr", "weights_present", "zoo_table_markdown"]

def _ensure_zoo() -> None:
    import afa.pvr.zoo  # noqa: F401  (registers the entries)


def list_pvrs() -> list[str]:
    _ensure_zoo()
    return list(_REGISTRY)


def get_spec(name: str) -> PVRSpec:
    _ensure_zoo()
    if name not in _REGISTRY:
        raise KeyError(f"unknown PVR {name!r}; known PVRs: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def weights_present(name: str, weights_dir: str | os.PathLike = "resources/weights") -> bool | None:
    """True/False whether the weight file is on disk; None for random-init controls."""
    spec = get_spec(name)
    if spec.random_init:
        return None
    try:
        W.resolve_weights(W.manifest_entry(name), weights_dir)
        return True
    except FileNotFoundError:
        return False


def _cnn_grid(net: nn.Module, size: tuple[int, int]) -> tuple[int, int]:
    """The final feature map's (h, w) at ``size``, measured (TF-"same" padding rounds up: 240 px -> 8 x 8)."""
    net.eval()  # BatchNorm in train mode would update the loaded running statistics
    with torch.no_grad():
        fmap = net.forward_features(torch.zeros(1, 3, *size))
    return int(fmap.shape[-2]), int(fmap.shape[-1])


def _wrap(spec: PVRSpec, model: nn.Module, random_init: bool, sha: str | None) -> PVR:
    label = display_label(spec.label, random_init)
    common = dict(random_init=random_init, weights_sha256=sha)
    if spec.family == "vit":
        return ViTPVR(
            spec.name,
            label,
            model,
            spec.prep,
            embed_dim=model.embed_dim,
            grid=tuple(model.patch_embed.grid_size),
            num_prefix_tokens=model.num_prefix_tokens,
            num_heads=model.blocks[-1].attn.num_heads,
            **common,
        )
    net = model.net if isinstance(model, ScaledInput) else model
    grid = _cnn_grid(net, spec.prep.size)
    return CNNPVR(spec.name, label, model, spec.prep, embed_dim=net.num_features, grid=grid, **common)


def create_pvr(
    name: str,
    weights_dir: str | os.PathLike = "resources/weights",
    device: str | torch.device = "cpu",
    *,
    pretrained: bool = True,
    manifest: str | os.PathLike | None = None,
) -> PVR:
    """Build a frozen PVR by registry name and load its weights.

    Args:
        name: registry key (``list_pvrs()``).
        weights_dir: folder holding the weight files named in the manifest.
        device: torch device ("cpu", "cuda", ...).
        pretrained: False builds the architecture with seeded random weights (labelled "random init").
        manifest: alternative manifest file (tests).

    Raises:
        KeyError: unknown name (lists the known ones).
        MissingWeightsError: the weight file is absent (names the file, its source and destination).
        ChecksumError: the file's sha256 differs from the manifest's or the lock's (gives both and the fix).
        KeyMapError: keys missing, left over, or dropped without a manifest `drop` pattern (names them).

    The first load of a file that neither the manifest nor the lock knows records it in the lock.
    """
    spec = get_spec(name)
    random_init = spec.random_init or not pretrained
    sha = None
    sd = None
    if not random_init:
        sd, sha, entry = W.load_checkpoint(name, weights_dir, manifest)  # verified against manifest / lock
    model = spec.build()
    if sd is not None:
        assert spec.key_map is not None, f"{name}: pretrained entry without key_map"
        target = model.net if isinstance(model, ScaledInput) else model
        mapped = spec.key_map(sd, target)
        W.check_drops(mapped, name, entry.drop, entry.drop_zero)  # every dropped key is listed
        W.load_into(target, mapped, name)
        log.info("%s: loaded weights (sha256 %s)", name, sha)
    return _wrap(spec, model, random_init, sha).to(device)


def zoo_table_markdown(weights_dir: str | os.PathLike | None = None) -> str:
    """The paper's Table I (the PVRs) rendered from the registry, as markdown.

    The "in paper" column says which entries are the paper's 14 ("Table I"), which are additions
    (e.g. DINOv3) and which are random-weight controls.

    Args:
        weights_dir: if given, adds a column with each entry's weights lock state there: "locked"
            (sha256 in the lock, or in the manifest for PyPI weights), "unlocked" (file present, not yet
            in the lock), "absent" (no file), "random init".
    """
    cols = ["PVR", "name", "in paper", "architecture", "objective", "data", "robotics", "source", "licence",
            "tokens", "input"]
    if weights_dir is not None:
        cols.append("weights")
    rows = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for name in list_pvrs():
        s = get_spec(name)
        label = display_label(s.label, s.random_init)
        cells = [label, f"`{name}`", s.in_paper, s.arch, s.objective, s.data, "yes" if s.robotics else "no",
                 s.source, s.licence, s.tokens, s.prep.describe_geometry()]
        if weights_dir is not None:
            cells.append("random init" if s.random_init else W.lock_state(name, weights_dir))
        rows.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(rows) + "\n"
