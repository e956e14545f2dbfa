"""Attention maps and the metrics computed on them (pure numpy; torch tensors are accepted).

Conventions
-----------
- A token attention is an array ``(..., L)`` over the ``L = h * w`` local tokens in row-major order
  (prefix tokens such as CLS or registers already removed), or ``(..., h, w)``. It need not be normalised:
  every metric normalises by the total mass first.
- An attention map is ``(..., H, W)`` on the image grid, made by :func:`upsample_attention`.

Upsampling
----------
``mode="block"`` (default) spreads each token's mass uniformly over the pixels of its block, so the map's
total mass equals the token attention's total mass exactly, also when ``H`` is not a multiple of ``h``
(pixel ``y`` belongs to token row ``floor(y * h / H)``; each token's mass is divided by its own pixel
count). ``mode="bilinear"`` interpolates the token attention as an image (half-pixel centres, as
``torch.nn.functional.interpolate(..., align_corners=False)``) and then rescales every map so that its
total mass equals the token attention's; it is smoother for figures but moves a little mass across block
borders.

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

__all__ = [
    "NO_ATTENTION_NOTE",
    "frame_attention",
    "as_numpy",
    "upsample_attention",
    "attention_entropy",
    "attention_mass",
    "top_mass_region",
    "jaccard",
]


def as_numpy(x: Any) -> np.ndarray:
    """A float64 numpy array from a numpy array, a list or a torch tensor (any device/dtype)."""
    if hasattr(x, "detach"):  # torch.Tensor, without importing torch here
        x = x.detach().float().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def _as_tokens(attn: Any, grid: tuple[int, int]) -> np.ndarray:
    """(..., h*w) or (..., h, w) -> (..., h, w) float64."""
    a = as_numpy(attn)
    h, w = int(grid[0]), int(grid[1])
    if a.ndim >= 2 and a.shape[-2:] == (h, w):
        return a
    if a.shape[-1] != h * w:
        raise ValueError(f"attention of shape {a.shape} does not match grid {h}x{w} ({h * w} tokens)")
    return a.reshape(*a.shape[:-1], h, w)


def _block_index(n_pixels: int, n_tokens: int) -> np.ndarray:
    """Token index of every pixel along one axis: floor(p * n_tokens / n_pixels)."""
    return (np.arange(n_pixels) * n_tokens) // n_pixels


def upsample_attention(
    attn: Any, grid: tuple[int, int], image_size: int | tuple[int, int], mode: str = "block"
) -> np.ndarray:
    """Spread a token attention onto the image grid, preserving its total mass.

    Args:
        attn: ``(..., h*w)`` or ``(..., h, w)`` token attention (numpy or torch).
        grid: token grid ``(h, w)``.
        image_size: ``H`` (square) or ``(H, W)``.
        mode: ``"block"`` (each token's mass spread uniformly over its pixel block) or ``"bilinear"``
            (interpolated, then rescaled to the same total mass); see the module docstring.

    Returns:
        ``(..., H, W)`` float64 map whose sum over ``(H, W)`` equals the sum of ``attn`` over its tokens.
    """
    tok = _as_tokens(attn, grid)
    h, w = tok.shape[-2:]
    H, W = (image_size, image_size) if np.isscalar(image_size) else (int(image_size[0]), int(image_size[1]))
    if H < h or W < w:
        raise ValueError(f"image size {H}x{W} is smaller than the token grid {h}x{w}")
    if mode == "block":
        iy, ix = _block_index(H, h), _block_index(W, w)
        count_y = np.bincount(iy, minlength=h).astype(np.float64)  # pixels per token row
        count_x = np.bincount(ix, minlength=w).astype(np.float64)
        per_pixel = tok / (count_y[:, None] * count_x[None, :])  # (..., h, w)
        return per_pixel[..., iy, :][..., ix]
    if mode == "bilinear":
        out = _bilinear(tok, H, W)
        total_in = tok.sum(axis=(-2, -1), keepdims=True)
        total_out = out.sum(axis=(-2, -1), keepdims=True)
        scale = np.divide(total_in, total_out, out=np.zeros_like(total_in), where=total_out != 0)
        return out * scale
    raise ValueError(f"mode must be 'block' or 'bilinear', got {mode!r}")


def _bilinear(tok: np.ndarray, H: int, W: int) -> np.ndarray:
    """Separable bilinear interpolation with half-pixel centres (align_corners=False), edges clamped."""
    h, w = tok.shape[-2:]

    def weights(n_out: int, n_in: int) -> np.ndarray:
        src = np.clip((np.arange(n_out) + 0.5) * n_in / n_out - 0.5, 0, n_in - 1)
        lo = np.floor(src).astype(int)
        hi = np.minimum(lo + 1, n_in - 1)
        frac = src - lo
        m = np.zeros((n_out, n_in))
        m[np.arange(n_out), lo] += 1 - frac
        m[np.arange(n_out), hi] += frac
        return m

    wy, wx = weights(H, h), weights(W, w)  # (H, h), (W, w)
    return np.einsum("Hh,...hw,Ww->...HW", wy, tok, wx)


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


NO_ATTENTION_NOTE = "no attention (CNN global feature)"


def frame_attention(feats: Any, source: str, policy: Any, proprio: np.ndarray,
                    batch_size: int = 64) -> np.ndarray | None:
    """Token attention ``(N, heads, L)`` of every cached frame from ``source``, or None where there is none.

    Args:
        feats: the cached features of the frames (tokens needed for ``query``).
        source: a pooling's ``attention_source``: ``pvr`` (the cached CLS attention; None for a CNN), ``query``
            (the trained policy's pooling query on the cached tokens, rounded through float16 as at
            training), ``none``.
        policy: the trained ``afa.policy.Policy`` (needed for ``query``). proprio: ``(N, 4)`` float32.
    """
    import torch

    if source == "pvr":
        return None if feats.attention is None else feats.attention.astype(np.float32)
    if source != "query":
        return None
    if policy is None:
        raise ValueError("a pooling with a learned query needs the trained policy for its attention")
    out = []
    with torch.inference_mode():
        for s in range(0, len(feats), batch_size):
            tok = torch.from_numpy(feats.tokens[s : s + batch_size]).float()
            g = torch.from_numpy(feats.global_feat[s : s + batch_size])
            _, attn = policy(tok, g, torch.from_numpy(np.asarray(proprio[s : s + batch_size], np.float32)), return_attention=True)
            out.append(attn.float().cpu().numpy())
    return np.concatenate(out)
