"""A PVR registry entry (``PVRSpec``) and the registry it goes into (``register_pvr``).

Below both the zoo (``afa.pvr.zoo``, which registers entries) and the registry's readers
(``afa.pvr.registry``), so neither imports the other back.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from afa.pvr.base import Preprocessing, ScaledInput

KeyMap = Callable[[Mapping[str, Any], nn.Module], Mapping[str, Any]]


@dataclass(frozen=True)
class PVRSpec:
    """One registry entry.

    Attributes:
        name: registry key (= config value = folder name).
        label: human name, e.g. "DINOv2 ViT-B/14".
        arch, objective, data, source, licence: Table I columns (source = the paper / repository).
        robotics: trained for robotics (VC-1, VIP, R3M, VFS-style video data count as robotics only
            when the publisher says so).
        family: "vit" or "cnn".
        timm_name, timm_kwargs: the architecture, built with ``timm.create_model``.
        prep: preprocessing (size, mean/std, value range).
        key_map: publisher checkpoint -> our state_dict (``afa.pvr.weights.map_*``); None for controls.
        random_init: a random-weight control (no weight file, fixed seed).
        scaled_input: the network takes 0-255 input and normalises itself (R3M, VIP).
        tokens: the token layout, in words.
        addition: not one of the paper's 14 simulation PVRs (Table I), e.g. DINOv3, which the paper
            uses only on the real robot; shown as such in the zoo table.
        adapt: applied to the timm model after it is built (seeded alike), where the publisher's forward
            differs from timm's (DINOv2's position interpolation: ``afa.pvr.dinov2``).
    """

    name: str
    label: str
    arch: str
    objective: str
    data: str
    source: str
    licence: str
    robotics: bool
    family: str
    timm_name: str
    prep: Preprocessing
    key_map: KeyMap | None = None
    timm_kwargs: dict[str, Any] = field(default_factory=dict)
    random_init: bool = False
    scaled_input: bool = False
    tokens: str = ""
    addition: bool = False
    adapt: Callable[[nn.Module], nn.Module] | None = None

    @property
    def in_paper(self) -> str:
        """Where the entry stands against the paper's Table I: "Table I", "addition" or "control"."""
        if self.random_init:
            return "control"
        return "addition" if self.addition else "Table I"

    def build(self) -> nn.Module:
        """The bare architecture with random weights (seeded: the same weights on every call)."""
        import timm

        from afa.core.utils import stable_hash

        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(stable_hash("pvr", self.name))
            net = timm.create_model(self.timm_name, pretrained=False, **self.timm_kwargs)
            if self.adapt is not None:
                net = self.adapt(net)
        return ScaledInput(net, self.prep.scale_rule) if self.scaled_input else net


_REGISTRY: dict[str, PVRSpec] = {}


def register_pvr(spec: PVRSpec) -> PVRSpec:
    """Add an entry; a duplicate name raises."""
    if spec.name in _REGISTRY:
        raise ValueError(f"PVR {spec.name!r} is already registered")
    if spec.family not in ("vit", "cnn"):
        raise ValueError(f"PVR {spec.name!r}: family must be 'vit' or 'cnn', got {spec.family!r}")
    _REGISTRY[spec.name] = spec
    return spec
