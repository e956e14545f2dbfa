"""``global``: the PVR's own global feature (CLS token for ViTs, channel average for CNNs), unchanged.

The paper calls this policy "PVR". Its attention, where there is one, is the PVR's own: the last block's
CLS-to-patch attention of a ViT, cached with the features (a CNN's global feature has none).
"""

from __future__ import annotations

import torch

from afa.policy.pooling.base import Grid, Pooling, register_pooling


@register_pooling("global")
class GlobalFeature(Pooling):
    """Identity on ``global_feat``; no trainable parameters, never reads the local tokens."""

    uses_tokens = False
    attention_source = "pvr"
    label = "PVR"
    paper_order = 0

    def __init__(self, in_features: int, grid: Grid | None = None) -> None:
        super().__init__(in_features, grid)
        self.out_features = self.in_features

    def pool(self, tokens: torch.Tensor | None, global_feat: torch.Tensor) -> tuple[torch.Tensor, None]:
        if global_feat.shape[-1] != self.in_features:
            raise ValueError(f"pooling 'global': global feature has {global_feat.shape[-1]} channels, expected {self.in_features}")
        return global_feat, None
