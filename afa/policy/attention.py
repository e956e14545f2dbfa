"""A policy's attention maps on the image: the token attention of a frame, upsampled to pixels.

Conventions
-----------
- A token attention is an array ``(..., L)`` over the ``L = h * w`` local tokens in row-major order
  (prefix tokens such as CLS or registers already removed), or ``(..., h, w)``. It need not be normalised.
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

The metrics computed on these maps are in ``afa.analysis.attention``; the real-robot branch draws the same maps.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["NO_ATTENTION_NOTE", "frame_attention", "as_numpy", "upsample_attention"]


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


NO_ATTENTION_NOTE = "no attention (CNN global feature)"


def frame_attention(feats: Any, source: str, policy: Any, proprio: np.ndarray,
                    batch_size: int = 64) -> np.ndarray | None:
    """Token attention ``(N, heads, L)`` of every cached frame from ``source``, or None where there is none.

    Args:
        feats: the cached features of the frames (tokens needed for ``query``).
        source: a pooling's ``attention_source``: ``pvr`` (the cached CLS attention; None for a CNN), ``query``
            (the trained policy's pooling query on the cached tokens, rounded through float16 as at
            training), ``none``.
        policy: the trained ``afa.policy.model.Policy`` (needed for ``query``). proprio: ``(N, 4)`` float32.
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
