"""Metrics of attention maps (pure numpy; torch tensors are accepted).

Token attentions and attention maps follow the conventions of ``afa.policy.attention`` (which makes the maps).

Metrics
-------
- :func:`attention_entropy`: Shannon entropy divided by ``log(L)``; 1 for a uniform attention, 0 for a
  one-hot one. Computed on the token attention, not on the upsampled map (upsampling adds a constant per
  block and would make the value depend on the image size).
- :func:`attention_mass`: fraction of a map's mass inside a boolean mask.
- :func:`top_mass_region`: the smallest set of pixels holding at least ``frac`` of the mass (Burns et al.
  2023 use 90 %), compared with a mask by :func:`jaccard`.
"""


from __future__ import annotations

from typing import Any

import numpy as np

from afa.policy import as_numpy

__all__ = ["attention_entropy", "attention_mass", "top_mass_region", "jaccard"]


def attention_entropy(attn: Any, token_dims: int = 1) -> np.ndarray:
    """Shannon entropy of an attention distribution, normalised by ``log(number of tokens)``.

    Args:
        attn: non-negative weights; the last ``token_dims`` axes are the tokens (``1`` for ``(..., L)``,
            ``2`` for ``(..., h, w)`` or an image map). Normalised to sum 1 here.
        token_dims: how many trailing axes index the tokens.

    Returns:
        ``(...)`` array in [0, 1]: 1 for a uniform attention, 0 for a one-hot one. NaN where the total
        mass is 0 or there is a single token.
    """
    a = as_numpy(attn)
    if token_dims < 1 or token_dims > a.ndim:
        raise ValueError(f"token_dims must be in 1..{a.ndim}, got {token_dims}")
    if np.any(a < 0):
        raise ValueError("attention weights must be non-negative")
    lead = a.shape[: a.ndim - token_dims]
    flat = a.reshape(*lead, -1)
    n = flat.shape[-1]
    total = flat.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = flat / total
        plogp = np.where(p > 0, p * np.log(np.where(p > 0, p, 1.0)), 0.0)
        ent = -plogp.sum(axis=-1) / np.log(n) if n > 1 else np.full(lead, np.nan)
    ent = np.where(total[..., 0] > 0, ent, np.nan)
    return np.clip(ent, 0.0, 1.0)


def attention_mass(attn_map: Any, mask: Any) -> np.ndarray:
    """Fraction of an attention map's mass that falls inside a mask.

    Args:
        attn_map: ``(..., H, W)`` non-negative map.
        mask: ``(H, W)`` or ``(..., H, W)`` boolean (or 0/1) mask, broadcast against the map.

    Returns:
        ``(...)`` array in [0, 1]; NaN where the map's total mass is 0.
    """
    a = as_numpy(attn_map)
    m = np.asarray(mask).astype(bool)
    if m.shape[-2:] != a.shape[-2:]:
        raise ValueError(f"mask {m.shape} and attention map {a.shape} differ in their last two axes")
    inside = (a * m).sum(axis=(-2, -1))
    total = a.sum(axis=(-2, -1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, inside / total, np.nan)


def top_mass_region(attn_map: Any, frac: float = 0.9) -> np.ndarray:
    """The smallest set of pixels whose attention mass reaches ``frac`` of the total.

    Pixels are taken in decreasing order of weight until the running sum reaches ``frac * total``; the
    pixel that crosses the threshold is included. Ties are broken by raster order.

    Args:
        attn_map: ``(..., H, W)`` non-negative map.
        frac: mass fraction in (0, 1].

    Returns:
        ``(..., H, W)`` boolean mask (all False where the map has no mass).
    """
    if not 0 < frac <= 1:
        raise ValueError(f"frac must be in (0, 1], got {frac}")
    a = as_numpy(attn_map)
    lead, (H, W) = a.shape[:-2], a.shape[-2:]
    flat = a.reshape(-1, H * W)
    order = np.argsort(-flat, axis=1, kind="stable")
    sorted_w = np.take_along_axis(flat, order, axis=1)
    csum = np.cumsum(sorted_w, axis=1)
    total = csum[:, -1:]
    # number of pixels needed: first index where the running sum reaches the threshold, plus one
    # (a small tolerance so that e.g. 0.9 of a sum of floats is not missed by rounding)
    reached = csum >= frac * total * (1 - 1e-12)
    k = np.where(total[:, 0] > 0, reached.argmax(axis=1) + 1, 0)
    keep_sorted = np.arange(H * W)[None, :] < k[:, None]
    out = np.zeros_like(keep_sorted)
    np.put_along_axis(out, order, keep_sorted, axis=1)
    return out.reshape(*lead, H, W)


def jaccard(a: Any, b: Any) -> np.ndarray:
    """Jaccard index (intersection over union) of boolean masks over their last two axes.

    Returns:
        ``(...)`` array in [0, 1]; NaN where both masks are empty (the index is undefined there).
    """
    x = np.asarray(a).astype(bool)
    y = np.asarray(b).astype(bool)
    inter = (x & y).sum(axis=(-2, -1))
    union = (x | y).sum(axis=(-2, -1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / np.maximum(union, 1), np.nan)
