"""Per-channel statistics of a training split's visual inputs, for ``Policy.set_feature_stats`` (train.feature_norm)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

__all__ = ["feature_stats"]


def feature_stats(global_feat: torch.Tensor, tokens: torch.Tensor | None, train_idx: np.ndarray,
                  block: int = 256) -> tuple[Any, ...]:
    """(mean, std) of the training frames' global features (N, C), and of their tokens (N, L, C) over frames and
    token positions when given (else None, None); population std, float64 sums over blocks of frames."""
    g = global_feat[train_idx].double()
    out: list[Any] = [g.mean(0).float(), g.std(0, unbiased=False).float()]
    if tokens is None:
        return (*out, None, None)
    c = tokens.shape[-1]
    s = torch.zeros(c, dtype=torch.float64)
    s2 = torch.zeros(c, dtype=torch.float64)
    n = 0
    idx = torch.as_tensor(train_idx)
    for start in range(0, len(idx), block):
        t = tokens[idx[start : start + block]].double().reshape(-1, c)
        s += t.sum(0)
        s2 += (t * t).sum(0)
        n += len(t)
    mean = s / n
    return (*out, mean.float(), (s2 / n - mean * mean).clamp_min(0).sqrt().float())
