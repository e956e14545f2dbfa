"""DINOv2's position embeddings, as DINOv2 computes them: its 37 x 37 table, interpolated at every forward.

Meta's ViT-B/14 file holds a position table for 518 px (37 x 37 patches + CLS). DINOv2's
``interpolate_pos_encoding`` (``dinov2/models/vision_transformer.py``) resizes that table at every
forward to the input's patch grid: bicubic, ``antialias=False`` and a *scale factor*
``(grid + interpolate_offset) / 37`` with ``interpolate_offset = 0.1`` (the hub backbones' settings,
``dinov2/hub/backbones.py``), not an output size. timm's checkpoint filter instead resizes once, with
antialiasing, to an exact size, which gives a different table. ``use_dinov2_positions`` turns timm's
``vit_base_patch14_dinov2`` into a model that keeps the whole table and interpolates it DINOv2's way.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from timm.models.vision_transformer import VisionTransformer
from torch import nn

__all__ = ["DINOV2_TABLE_GRID", "DINOV2_INTERPOLATE_OFFSET", "interpolate_pos_encoding", "DinoV2PositionsViT",
           "use_dinov2_positions"]

DINOV2_TABLE_GRID = 37  # 518 px / 14
DINOV2_INTERPOLATE_OFFSET = 0.1
DINOV2_INTERPOLATE_ANTIALIAS = False


def interpolate_pos_encoding(pos_embed: torch.Tensor, grid: tuple[int, int],
                             offset: float = DINOV2_INTERPOLATE_OFFSET,
                             antialias: bool = DINOV2_INTERPOLATE_ANTIALIAS) -> torch.Tensor:
    """(1, 1 + M*M, C) table -> (1, 1 + gh*gw, C) for a (gh, gw) patch grid (rows, columns), DINOv2's way."""
    n = pos_embed.shape[1] - 1
    gh, gw = grid
    if n == gh * gw and gh == gw:
        return pos_embed
    dtype = pos_embed.dtype
    table = pos_embed.float()
    m = int(math.sqrt(n))
    if m * m != n:
        raise ValueError(f"position table of {n} patches is not square")
    dim = table.shape[-1]
    kw = {"scale_factor": ((gh + offset) / m, (gw + offset) / m)} if offset else {"size": (gh, gw)}
    patch = F.interpolate(table[:, 1:].reshape(1, m, m, dim).permute(0, 3, 1, 2), mode="bicubic",
                          antialias=antialias, **kw)
    if tuple(patch.shape[-2:]) != (gh, gw):
        raise ValueError(f"interpolated position grid {tuple(patch.shape[-2:])} != {(gh, gw)}")
    patch = patch.permute(0, 2, 3, 1).reshape(1, -1, dim)
    return torch.cat((table[:, :1], patch), dim=1).to(dtype)


class DinoV2PositionsViT(VisionTransformer):
    """timm's ViT with DINOv2's position step: CLS prepended, then the table interpolated to the grid added."""

    keeps_whole_pos_embed = True  # the key map leaves the publisher's table as it is

    def _pos_embed(self, x: torch.Tensor) -> torch.Tensor:
        if self.dynamic_img_size or self.reg_token is not None or self.no_embed_class:
            raise NotImplementedError("DINOv2 positions: fixed image size, no registers, CLS in the table")
        x = torch.cat([self.cls_token.expand(x.shape[0], -1, -1), x], dim=1)
        return self.pos_drop(x + interpolate_pos_encoding(self.pos_embed, tuple(self.patch_embed.grid_size)))


def use_dinov2_positions(net: nn.Module) -> nn.Module:
    """Give a timm DINOv2 ViT the publisher's whole 37 x 37 position table and DINOv2's interpolation."""
    if type(net) is not VisionTransformer:
        raise TypeError(f"use_dinov2_positions expects a timm VisionTransformer, got {type(net).__name__}")
    dim = net.pos_embed.shape[-1]
    table = torch.randn(1, 1 + DINOV2_TABLE_GRID**2, dim) * 0.02  # timm's init scale; seeded by the caller
    net.pos_embed = nn.Parameter(table)
    net.__class__ = DinoV2PositionsViT
    return net
