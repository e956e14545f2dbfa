"""``pvr``: the PVR's own global feature (CLS token for ViTs, channel average for ResNets), unchanged."""

from __future__ import annotations

import torch

from afa.pooling.base import Grid, Pooling, register_pooling


@register_pooling("pvr")
class PVRPooling(Pooling):
    """Identity on ``global_feat``; no trainable parameters, never reads the local tokens."""

    uses_tokens = False

    def __init__(self, in_features: int, grid: Grid | None = None) -> None:
        super().__init__(in_features, grid)
        self.out_features = self.in_features

    def pool(self, tokens: torch.Tensor | None, global_feat: torch.Tensor) -> tuple[torch.Tensor, None]:
        if global_feat.shape[-1] != self.in_features:
            raise ValueError(f"pvr pooling: global feature has {global_feat.shape[-1]} channels, expected {self.in_features}")
        return global_feat, None
