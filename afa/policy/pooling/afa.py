"""``afa``: Attentive Feature Aggregation (the paper's cross-attention with one trainable query).

    AFA(q, F) = softmax(q (F W_K)^T / sqrt(d_k)) F W_V,   per head, heads concatenated.

Heads: 64-dimensional (the paper: 12 heads for ViT-B's 768 channels, 32 for ResNet-50's 2048), derived
from the channel count, never hard-coded: ``num_heads = ceil(C / head_dim)`` and the key/value width is
``num_heads * head_dim``. When C is a multiple of 64 this is C itself (768 -> 12, 2048 -> 32,
EfficientNet's 1280 -> 20, ViT-S 384 -> 6, ViT-Ti 192 -> 3); otherwise the projections widen C to the next
multiple of 64 (e.g. 100 -> 2 heads, width 128), so every head keeps 64 dimensions.
As in the paper there is no output projection, residual or MLP after the attention (timm's
AttentionPoolLatent has them), and no LayerNorm on the keys (V-JEPA's pooler has one).

Computation: with a single query, q . (W_K F_l + b_K) = (q W_K) . F_l + q . b_K, and since every
attention row sums to 1, sum_l a_l (W_V F_l + b_V) = W_V (sum_l a_l F_l) + b_V. The module uses these
exact identities, which avoid projecting every token (L x C x C multiply-adds) and cost only
L x C x heads; tests check it against attention written out by hand and against
``scaled_dot_product_attention``. The attention weights are always materialised (B, heads, L),
because the attention metrics need them (fused kernels return none).
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import nn

from afa.policy.pooling.base import Grid, Pooling, register_pooling

__all__ = ["AttentiveFeatureAggregation", "afa_heads"]


def afa_heads(in_features: int, head_dim: int = 64) -> int:
    """Number of heads for C channels: ceil(C / head_dim) (12 for 768, 32 for 2048, 20 for 1280)."""
    return max(1, math.ceil(int(in_features) / int(head_dim)))


@register_pooling("afa")
class AttentiveFeatureAggregation(Pooling):
    attention_source = "query"
    label = "PVR+AFA"
    paper_order = 3

    def __init__(
        self,
        in_features: int,
        grid: Grid | None = None,
        head_dim: int = 64,
        num_heads: int | None = None,
        query_init_std: float = 0.02,
    ) -> None:
        super().__init__(in_features, grid)
        if int(head_dim) < 1:
            raise ValueError(f"pooling 'afa': head_dim must be >= 1, got {head_dim}")
        self.head_dim = int(head_dim)
        self.num_heads = int(num_heads) if num_heads else afa_heads(self.in_features, self.head_dim)
        self.query_init_std = float(query_init_std)
        inner = self.num_heads * self.head_dim
        self.query = nn.Parameter(torch.empty(inner))
        nn.init.trunc_normal_(self.query, std=self.query_init_std)  # small: attention starts near uniform
        self.key = nn.Linear(self.in_features, inner)
        self.value = nn.Linear(self.in_features, inner)
        self.scale = self.head_dim**-0.5
        self.out_features = inner

    def extra_kwargs(self) -> dict[str, Any]:
        return {"head_dim": self.head_dim, "num_heads": self.num_heads, "query_init_std": self.query_init_std}

    def attention(self, tokens: torch.Tensor) -> torch.Tensor:
        """Softmax attention of the query over the tokens: (B, heads, L), rows sum to 1."""
        nh, d, c = self.num_heads, self.head_dim, self.in_features
        q = self.query.view(nh, d)
        u = torch.einsum("hd,hdc->hc", q, self.key.weight.view(nh, d, c))  # q W_K per head: (heads, C)
        qb = (q * self.key.bias.view(nh, d)).sum(-1)  # q . b_K: (heads,) (constant over tokens)
        logits = (torch.einsum("...lc,hc->...hl", tokens, u) + qb[:, None]) * self.scale
        return torch.softmax(logits, dim=-1)

    def pool(self, tokens: torch.Tensor | None, global_feat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if tokens is None:
            raise ValueError("pooling 'afa' needs the local tokens")
        nh, d, c = self.num_heads, self.head_dim, self.in_features
        attn = self.attention(tokens)  # (B, heads, L)
        pooled = torch.einsum("...hl,...lc->...hc", attn, tokens)  # sum_l a_l F_l per head: (B, heads, C)
        out = torch.einsum("...hc,hdc->...hd", pooled, self.value.weight.view(nh, d, c)) + self.value.bias.view(nh, d)
        return out.flatten(-2), attn  # (B, heads * head_dim), (B, heads, L)
