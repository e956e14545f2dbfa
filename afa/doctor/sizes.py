"""A run's projected disk and memory from its config: frames x tokens x channels x bytes.

The feature cache of one (PVR, task) holds ``tokens`` float16 (N, L, C), ``global_feat`` float32 (N, C)
and, for the ViTs, ``attention`` float16 (N, heads, L) (``afa.io.features``); N is the task's demo frames
(``demos.n_episodes x demos.max_steps``, an upper bound) plus its validation episodes'. A policy checkpoint
holds the policy's float32 parameters (``afa.policy.Policy``). (L, C, heads) come from the architecture
itself, built on PyTorch's ``meta`` device (no memory, no weights).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

__all__ = ["Projection", "pvr_dims", "project_sizes", "cache_frames"]


@functools.cache
def pvr_dims(name: str) -> tuple[int, int, int, tuple[int, int]]:
    """(tokens L, channels C, attention heads (0 for the CNNs), patch grid (h, w)) of a PVR's feature cache."""
    import timm
    import torch

    from afa.pvr import get_spec

    spec = get_spec(name)
    size = spec.prep.size if isinstance(spec.prep.size, tuple) else (spec.prep.size, spec.prep.size)
    with torch.device("meta"):
        net = timm.create_model(spec.timm_name, pretrained=False, **spec.timm_kwargs)
        out = net.forward_features(torch.empty(1, 3, *size))
    if out.ndim == 4:  # CNN: (1, C, h, w), every cell a token
        return out.shape[2] * out.shape[3], out.shape[1], 0, (out.shape[2], out.shape[3])
    heads = net.blocks[-1].attn.num_heads if hasattr(net, "blocks") else 0
    grid = tuple(net.patch_embed.grid_size) if hasattr(net, "patch_embed") else (1, 1)
    return out.shape[1], out.shape[2], heads, grid


def cache_frames(cfg: dict) -> int:
    """Upper bound of the frames of one task's feature cache (training and validation demos)."""
    d = cfg["demos"]
    return (d["n_episodes"] + d.get("n_val_episodes", 0)) * d["max_steps"]


def frame_bytes(dims: tuple) -> int:
    L, C, heads, _ = dims
    return L * C * 2 + C * 4 + heads * L * 2 + 8  # tokens f16, global f32, attention f16, episode/step i32


@dataclass(frozen=True)
class Projection:
    """Bytes a run writes: the feature caches and the policy checkpoints, and the largest single cache."""

    cache_bytes: int
    checkpoint_bytes: int
    largest_cache_bytes: int
    largest_cache: str
    per_pvr: dict[str, int]

    @property
    def total_bytes(self) -> int:
        return self.cache_bytes + self.checkpoint_bytes


def policy_bytes(cfg: dict, dims: tuple, pooling: str) -> int:
    """float32 bytes of one policy's parameters (the model built on the meta device)."""
    import torch

    from afa.policy import Policy
    from afa.policy.pooling import create_pooling

    _, C, _, grid = dims
    kwargs = (cfg.get("pooling_params") or {}).get(pooling) or {}
    with torch.device("meta"):
        net = Policy(create_pooling(pooling, C, grid, **kwargs), hidden=tuple(cfg["train"]["hidden"]))
    return sum(p.numel() for p in net.parameters()) * 4


def project_sizes(cfg: dict) -> Projection:
    """The run's projected feature-cache and checkpoint bytes (tasks x PVRs caches, x poolings x seeds
    checkpoints)."""
    tasks, seeds = len(cfg["tasks"]), len(cfg["seeds"])
    frames = cache_frames(cfg)
    per_pvr, ckpt = {}, 0
    for pvr in cfg["pvrs"]:
        dims = pvr_dims(pvr)
        per_pvr[pvr] = frames * frame_bytes(dims)
        for pooling in cfg["poolings"]:
            ckpt += tasks * seeds * _checkpoint_bytes(cfg, dims, pooling)
    largest = max(per_pvr, key=per_pvr.get)
    return Projection(sum(per_pvr.values()) * tasks, ckpt, per_pvr[largest], largest, per_pvr)


def _checkpoint_bytes(cfg: dict, dims: tuple, pooling: str) -> int:
    # the optimiser's two Adam moments are not saved; a seed's checkpoint is its parameters
    return policy_bytes(cfg, dims, pooling)
