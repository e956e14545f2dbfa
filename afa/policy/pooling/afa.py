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

Kernels: the four products with the tokens (the logits F (q W_K)^T, the pooled sum a^T F and their two
gradients) have one side as thin as the number of heads (3 for ViT-Ti), where a matrix-multiply kernel runs
far below its rate. ``_QueryPool`` is the forward and backward written out with shapes picked by measurement
(bench/README.md, "Training against its floor"); with few heads: the logits one (B L, C) x (C, heads)
product, the pooled sum and the attention gradient per-sample products with the tokens row-major, and the
gradient of q W_K per-sample products summed over the batch (autograd's choice for the einsum formulation,
one (C, B L) x (B L, heads) product over the transposed tokens, took half of ViT-Ti's step). The same maths
as the einsum formulation it replaced, to float32 rounding (tested against it, values and gradients, at both
default token maps).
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

    def _key_query(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(q W_K per head (heads, C), q . b_K per head (heads,)), each scaled by 1/sqrt(head_dim)."""
        nh, d, c = self.num_heads, self.head_dim, self.in_features
        q = self.query.view(nh, d)
        u = torch.einsum("hd,hdc->hc", q, self.key.weight.view(nh, d, c))
        qb = (q * self.key.bias.view(nh, d)).sum(-1)  # constant over tokens
        return u * self.scale, qb * self.scale

    def _attend(self, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(pooled sum_l a_l F_l (..., heads, C), attention (..., heads, L)) for tokens (..., L, C)."""
        if tokens.dim() < 2:
            raise ValueError(f"pooling 'afa' needs tokens (..., L, C), got shape {tuple(tokens.shape)}")
        lead, (n_tok, c) = tokens.shape[:-2], tokens.shape[-2:]
        u, qb = self._key_query()
        pooled, attn = _QueryPool.apply(tokens.reshape(-1, n_tok, c), u, qb)
        return pooled.view(*lead, *pooled.shape[1:]), attn.view(*lead, *attn.shape[1:])

    def attention(self, tokens: torch.Tensor) -> torch.Tensor:
        """Softmax attention of the query over the tokens: (B, heads, L), rows sum to 1."""
        return self._attend(tokens)[1]

    def pool(self, tokens: torch.Tensor | None, global_feat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if tokens is None:
            raise ValueError("pooling 'afa' needs the local tokens")
        nh, d, c = self.num_heads, self.head_dim, self.in_features
        pooled, attn = self._attend(tokens)  # (B, heads, C), (B, heads, L)
        out = torch.einsum("...hc,hdc->...hd", pooled, self.value.weight.view(nh, d, c)) + self.value.bias.view(nh, d)
        return out.flatten(-2), attn  # (B, heads * head_dim), (B, heads, L)


WIDE_HEADS = 8
"""From this many heads on, the products run with the heads as the rows of one matrix ((heads, B L) logits);
below it, with the tokens as the rows ((B L, heads) logits). Each was the faster on this project's 2-core CPU
at the default run's maps (3 heads: ViT-Ti; 20: EfficientNet-Lite0; bench/README.md). Both are the same maths."""


class _QueryPool(torch.autograd.Function):
    """softmax_l(F u^T + qb) per head and the pooled sum a^T F, with a hand-written backward (module docstring).

    tokens (B, L, C) are frozen PVR features in training (their gradient is computed only when asked for);
    u (heads, C) and qb (heads,) are already scaled.
    Returns (pooled (B, heads, C), attention (B, heads, L)).
    """

    generate_vmap_rule = True  # the seeds stacked with torch.func.vmap (afa.policy.seeds.StackedSeeds)

    @staticmethod
    def forward(tokens: torch.Tensor, u: torch.Tensor, qb: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, n_tok, c = tokens.shape
        flat, nh = tokens.reshape(b * n_tok, c), u.shape[0]
        if nh < WIDE_HEADS:  # (B L, C) x (C, heads), then (B, heads, L) as a view
            logits = torch.addmm(qb, flat, u.t()).view(b, n_tok, nh).transpose(1, 2)
        else:  # (heads, C) x (C, B L), then (B, heads, L) as a view
            logits = torch.addmm(qb[:, None], u, flat.t()).view(nh, b, n_tok).transpose(0, 1)
        attn = torch.softmax(logits, dim=-1).contiguous()  # (B, heads, L)
        return torch.bmm(attn, tokens), attn  # pooled (B, heads, C)

    @staticmethod
    def setup_context(ctx: Any, inputs: tuple[torch.Tensor, ...], output: tuple[torch.Tensor, torch.Tensor]) -> None:
        ctx.save_for_backward(inputs[0], inputs[1], output[1])
        ctx.set_materialize_grads(False)  # training reads only the pooled output: no zero gradient of the weights

    @staticmethod
    def backward(ctx: Any, g_pooled: torch.Tensor | None, g_attn: torch.Tensor | None) -> tuple[Any, Any, Any]:
        tokens, u, attn = ctx.saved_tensors  # (B, L, C), (heads, C), (B, heads, L)
        g = g_attn  # dLoss/da: (B, heads, L)
        nh = attn.shape[1]
        if g_pooled is not None:  # through the pooled sum
            if nh < WIDE_HEADS:
                g_a = torch.bmm(tokens, g_pooled.transpose(1, 2)).transpose(1, 2)
            else:
                g_a = torch.bmm(g_pooled, tokens.transpose(1, 2))
            g = g_a if g is None else g + g_a
        if g is None:
            return None, None, None
        g_logits = attn * (g - (attn * g).sum(-1, keepdim=True))  # the softmax's backward
        if nh < WIDE_HEADS:
            g_u = torch.bmm(g_logits, tokens).sum(0)  # (heads, C)
        else:
            g_u = g_logits.transpose(0, 1).reshape(nh, -1) @ tokens.reshape(-1, tokens.shape[-1])
        g_tokens = None
        if ctx.needs_input_grad[0]:
            g_tokens = torch.matmul(g_logits.transpose(1, 2), u)  # through the logits: (B, L, C)
            if g_pooled is not None:
                g_tokens = g_tokens + torch.bmm(attn.transpose(1, 2), g_pooled)  # through the pooled sum
        return g_tokens, g_u, g_logits.sum((0, 2))
