"""``tl``: TokenLearner v1.0 (Ryoo et al. 2021), as the paper writes it.

    A^(m) = sigmoid(phi_m(F)),   T^(m) = 1/(h w) sum_ij A_ij^(m) * F_ij,   m = 1..M
phi is the v1.0 reference's small conv function: LayerNorm over channels, then ``conv_layers`` 3x3
convolutions (no bias, 'same' padding) C -> M -> ... -> M with GELU between them (the reference uses 4).
The M tokens are flattened into one vector of M x C (default: what the policy sees, no projection);
``out_dim=D`` adds a Linear(M C -> D) instead (useful for 2048-channel ResNets, where M C = 16384).
v1.1 (RT-1: MLP + softmax + weighted sum) is not what the paper describes and is not used.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from afa.policy.pooling.base import Grid, Pooling, register_pooling


@register_pooling("tl")
class TokenLearner(Pooling):
    label = "PVR+TL"
    paper_order = 1

    def __init__(
        self,
        in_features: int,
        grid: Grid | None,
        num_tokens: int = 8,
        conv_layers: int = 4,
        out_dim: int | None = None,
    ) -> None:
        super().__init__(in_features, grid)
        if self.grid is None:
            raise ValueError("pooling 'tl' (TokenLearner) needs a token grid (h, w) for its convolutions")
        if int(num_tokens) < 1 or int(conv_layers) < 1:
            raise ValueError(f"pooling 'tl': num_tokens and conv_layers must be >= 1, got {num_tokens}, {conv_layers}")
        self.num_tokens = int(num_tokens)
        self.conv_layers = int(conv_layers)
        self.out_dim = int(out_dim) if out_dim else None
        self.norm = nn.LayerNorm(self.in_features)
        layers: list[nn.Module] = []
        for k in range(self.conv_layers):
            c_in = self.in_features if k == 0 else self.num_tokens
            layers.append(nn.Conv2d(c_in, self.num_tokens, kernel_size=3, padding=1, bias=False))
            if k < self.conv_layers - 1:
                layers.append(nn.GELU())
        self.phi = nn.Sequential(*layers)
        self.proj = nn.Linear(self.num_tokens * self.in_features, self.out_dim) if self.out_dim else None
        self.out_features = self.out_dim or self.num_tokens * self.in_features

    def extra_kwargs(self) -> dict[str, Any]:
        return {"num_tokens": self.num_tokens, "conv_layers": self.conv_layers, "out_dim": self.out_dim}

    def attention_maps(self, tokens: torch.Tensor) -> torch.Tensor:
        """A = sigmoid(phi(F)): (B, M, L) for tokens (B, L, C)."""
        h, w = self.grid  # type: ignore[misc]
        x = self.norm(tokens).transpose(-1, -2)  # (B, C, L)
        x = x.reshape(*x.shape[:-1], h, w)  # (B, C, h, w)
        return torch.sigmoid(self.phi(x)).flatten(-2)  # (B, M, L)

    def pool(self, tokens: torch.Tensor | None, global_feat: torch.Tensor) -> tuple[torch.Tensor, None]:
        if tokens is None:
            raise ValueError("pooling 'tl' needs the local tokens")
        a = self.attention_maps(tokens)  # (B, M, L)
        t = torch.einsum("bml,blc->bmc", a, tokens) / tokens.shape[-2]  # spatial mean of A * F: (B, M, C)
        t = t.flatten(-2)  # (B, M C)
        return (self.proj(t) if self.proj is not None else t), None
