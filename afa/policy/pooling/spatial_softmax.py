"""``ss``: Spatial Softmax (Finn et al. 2016; the paper's equations; robomimic's keypoint variant).

For every channel d of the map F (h x w x D):
    s_ij^(d) = exp(f_ij^(d) / T) / sum_i'j' exp(f_i'j'^(d) / T)
    x^(d) = sum_ij s_ij^(d) x_j,    y^(d) = sum_ij s_ij^(d) y_i,    x_j, y_i on linspace(-1, 1)
and the output is (x^(1), y^(1), x^(2), y^(2), ...) of width 2 D.

Choices (documented, configurable):
- ``keypoints=K`` (default 32, as robomimic and diffusion_policy): a 1x1 convolution (a Linear over the
  channels of every token) first maps the C channels to K keypoint maps, so the output is 2 K. A raw ViT-B
  map would otherwise give 2 x 768 coordinates, most of them from channels that carry no spatial meaning.
  ``keypoints=None`` (or 0) applies the paper's formula to the C channels directly (output 2 C).
- ``learnable_temperature=True`` (default): T is learned, parametrised as exp(log T) so that it stays
  positive (robomimic learns T itself, which can cross zero); initial T = ``temperature`` (1.0).
Tokens are row-major: token index = i * w + j, i the row (y, top = -1), j the column (x, left = -1).
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import nn

from afa.policy.pooling.base import Grid, Pooling, register_pooling


@register_pooling("ss")
class SpatialSoftmax(Pooling):
    label = "PVR+SS"
    paper_order = 2

    def __init__(
        self,
        in_features: int,
        grid: Grid | None,
        keypoints: int | None = 32,
        temperature: float = 1.0,
        learnable_temperature: bool = True,
    ) -> None:
        super().__init__(in_features, grid)
        if self.grid is None:
            raise ValueError("pooling 'ss' (Spatial Softmax) needs a token grid (h, w); this PVR gives none")
        if not temperature > 0:
            raise ValueError(f"pooling 'ss': temperature must be > 0, got {temperature}")
        keypoints = int(keypoints) if keypoints else None
        if keypoints is not None and keypoints < 0:
            raise ValueError(f"pooling 'ss': keypoints must be >= 0 (0/None = per channel), got {keypoints}")
        self.keypoints = keypoints
        self.temperature_init = float(temperature)
        self.learnable_temperature = bool(learnable_temperature)
        self.proj = nn.Linear(self.in_features, keypoints) if keypoints else None  # the 1x1 convolution
        n_maps = keypoints if keypoints else self.in_features
        log_t = torch.tensor(math.log(temperature))
        if self.learnable_temperature:
            self.log_temperature = nn.Parameter(log_t)
        else:
            self.register_buffer("log_temperature", log_t)
        self.out_features = 2 * n_maps

    def extra_kwargs(self) -> dict[str, Any]:
        return {
            "keypoints": self.keypoints,
            "temperature": self.temperature_init,
            "learnable_temperature": self.learnable_temperature,
        }

    def positions(self, dtype: torch.dtype, device: torch.device | str = "cpu") -> torch.Tensor:
        """(L, 2) coordinates (x_j, y_i) of the row-major tokens on linspace(-1, 1), made in ``dtype``."""
        h, w = self.grid  # type: ignore[misc]
        ys = torch.linspace(-1.0, 1.0, h, dtype=dtype, device=device)
        xs = torch.linspace(-1.0, 1.0, w, dtype=dtype, device=device)
        yy, xx = torch.meshgrid(ys, xs, indexing="ij")
        return torch.stack([xx.reshape(-1), yy.reshape(-1)], dim=1)

    def pool(self, tokens: torch.Tensor | None, global_feat: torch.Tensor) -> tuple[torch.Tensor, None]:
        if tokens is None:
            raise ValueError("pooling 'ss' needs the local tokens")
        feats = self.proj(tokens) if self.proj is not None else tokens  # (B, L, K)
        logits = feats / self.log_temperature.exp()
        s = torch.softmax(logits, dim=-2)  # softmax over the L = h*w locations, per map
        coords = torch.einsum("...lk,ld->...kd", s, self.positions(s.dtype, s.device))  # (B, K, 2): (E[x], E[y])
        return coords.flatten(-2), None  # (B, 2K): x1, y1, x2, y2, ...
