"""Several camera views as one frame: ``SideBySide(pvr, views)`` encodes each view on its own.

A frame of ``k`` views is the views placed side by side, uint8 (B, H, k * W, 3) (the layout the real
branch's importer writes for an entry with several cameras, and ``afa.robots.deploy`` builds from the
robot's cameras in the same order). ``encode`` cuts it into the ``k`` views, runs the PVR on each at its
own input size, as it would on a single camera, and returns

- ``tokens`` (B, h * k * w, C): the views' token grids side by side, one (h, k * w) grid, row-major;
- ``global_feat`` (B, C): the mean of the views' global features (the input width of a single view);
- ``attention`` (B, heads, h * k * w): the views' CLS attention maps on the same grid, or None.

So every pooling sees one token set (AFA: one query attending over both views' tokens; Spatial Softmax and
TokenLearner: one (h, k * w) feature map) and the feature cache, training and attention figures need no
change. ``preprocessing`` records ``views`` so a cache of two views never passes for one of a single view.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from afa.pvr.base import PVROutput

__all__ = ["SideBySide", "with_views", "split_views", "join_views"]


def split_views(images: torch.Tensor, views: int) -> torch.Tensor:
    """uint8 (B, H, k * W, 3) -> (B * k, H, W, 3), view-major within each frame (frame 0's views first)."""
    b, h, w, c = images.shape
    if w % views:
        raise ValueError(f"a frame of {views} views side by side must have a width divisible by {views}, got {w}")
    return images.reshape(b, h, views, w // views, c).permute(0, 2, 1, 3, 4).reshape(b * views, h, w // views, c)


def join_views(x: torch.Tensor, views: int, grid: tuple[int, int]) -> torch.Tensor:
    """(B * k, ..., h * w) per-view maps (last dim row-major over ``grid``) -> (B, ..., h * k * w) side by side."""
    h, w = grid
    lead = x.shape[1:-1]
    y = x.reshape(-1, views, *lead, h, w)  # (B, k, ..., h, w)
    y = y.movedim(1, -2)  # (B, ..., h, k, w)
    return y.reshape(y.shape[0], *lead, h * views * w)


class SideBySide(nn.Module):
    """A frozen PVR over frames of ``views`` camera views side by side (see the module docstring)."""

    def __init__(self, pvr: Any, views: int) -> None:
        super().__init__()
        if int(views) < 2:
            raise ValueError(f"SideBySide needs 2 or more views, got {views}")
        self.pvr = pvr
        self.views = int(views)
        for k in ("name", "label", "embed_dim", "num_prefix_tokens", "num_heads", "random_init", "weights_sha256",
                  "has_attention"):  # fmt: skip
            setattr(self, k, getattr(pvr, k))
        self.grid = (pvr.grid[0], self.views * pvr.grid[1])
        self.num_tokens = self.grid[0] * self.grid[1]

    @property
    def preprocessing(self) -> dict[str, Any]:
        return {**self.pvr.preprocessing, "views": self.views}

    @property
    def device(self) -> torch.device:
        return self.pvr.device

    def train(self, mode: bool = True) -> SideBySide:  # frozen, as the PVR is
        return super().train(False)

    @torch.inference_mode()
    def encode(self, images: torch.Tensor) -> PVROutput:
        if images.dtype != torch.uint8 or images.ndim != 4 or images.shape[-1] != 3:
            raise ValueError(f"{self.name}: expected uint8 (B, H, W, 3) images, got {images.dtype} {tuple(images.shape)}")
        b, k = images.shape[0], self.views
        out = self.pvr.encode(split_views(images, k))
        global_feat = out.global_feat.reshape(b, k, -1).mean(1)
        tokens = join_views(out.tokens.transpose(1, 2), k, self.pvr.grid).transpose(1, 2)
        attention = None if out.attention is None else join_views(out.attention, k, self.pvr.grid)
        return PVROutput(global_feat, tokens.contiguous(), attention)

    def forward(self, images: torch.Tensor) -> PVROutput:
        return self.encode(images)


def with_views(pvr: Any, views: int) -> Any:
    """``pvr`` itself for one view, ``SideBySide(pvr, views)`` for several."""
    if isinstance(views, bool) or not isinstance(views, int) or views < 1:
        raise ValueError(f"views must be a positive integer, got {views!r}")
    return pvr if views == 1 else SideBySide(pvr, views)
