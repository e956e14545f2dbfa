"""The PVR interface: a frozen vision model that owns its preprocessing and returns global + local features.

``PVR.encode(images)`` takes uint8 (B, H, W, 3) images and returns a ``PVROutput``:
- ``global_feat`` (B, C): CLS token for ViTs, channel average of the last feature map for CNNs;
- ``tokens`` (B, h*w, C): per-patch tokens of the last layer after the final norm (ViTs), or the
  channel vectors of the last feature map's h x w positions (CNNs), row-major over the grid;
- ``attention`` (B, heads, h*w) or None: the last block's CLS-to-patch attention per head (ViTs).

Prefix tokens (CLS, registers) are removed from ``tokens`` and ``attention``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["PVROutput", "PVR", "Preprocessing", "IMAGENET_MEAN", "IMAGENET_STD"]

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)
HALF = (0.5, 0.5, 0.5)


class PVROutput(NamedTuple):
    global_feat: torch.Tensor  # (B, C) float32
    tokens: torch.Tensor  # (B, L, C) float32, L = h * w
    attention: torch.Tensor | None  # (B, heads, L) float32, or None for CNNs


INTERPOLATIONS = ("bilinear", "bicubic")
RESIZE_WHEN = ("always", "size_differs")
SCALE_RULES = ("always", "if_max_above_2")


@dataclass(frozen=True)
class Preprocessing:
    """Everything between the uint8 image and the network's input, in one place.

    Two geometric recipes, both antialiased like torchvision's tensor transforms:
    - ``resize_short=None``: resize straight to ``size`` (no crop), only when the input size differs;
    - ``resize_short=N``: torchvision ``Resize(N)`` (shorter side to N, the longer one scaled and
      truncated) then ``CenterCrop(size)``, as the publisher's evaluation transform does, applied
      ``always`` or only when the input is not already ``size`` (``resize_when="size_differs"``,
      VIP's own rule; R3M's forward never resizes, and the zoo applies VIP's rule to its non-224 input).

    Attributes:
        size: (height, width) the network gets.
        mean, std: per-channel normalisation applied after scaling, or None (no normalisation here).
        value_range: 1.0 (scale to [0, 1]) or 255.0 (the network takes 0-255 values, as R3M and VIP
            do: their own forward divides by 255 and normalises, and that step is part of the model).
        resize_short: shorter side of the resize before the centre crop, or None (plain resize, no crop).
        interpolation: "bilinear" or "bicubic".
        resize_when: "always" or "size_differs" (only with ``resize_short``).
        scale_rule: for networks that scale their own input (``value_range=255``): "always" divide by
            255 (R3M) or "if_max_above_2" (VIP: only when the batch's maximum exceeds 2).
        reference: the publisher's transform this follows, in words.
        note: anything the network itself does to its input (for the record).
    """

    size: tuple[int, int] = (224, 224)
    mean: tuple[float, float, float] | None = IMAGENET_MEAN
    std: tuple[float, float, float] | None = IMAGENET_STD
    value_range: float = 1.0
    resize_short: int | None = None
    interpolation: str = "bilinear"
    resize_when: str = "size_differs"
    scale_rule: str = "always"
    reference: str = ""
    note: str = ""

    def __post_init__(self) -> None:
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"Preprocessing: interpolation {self.interpolation!r} not in {INTERPOLATIONS}")
        if self.resize_when not in RESIZE_WHEN:
            raise ValueError(f"Preprocessing: resize_when {self.resize_when!r} not in {RESIZE_WHEN}")
        if self.scale_rule not in SCALE_RULES:
            raise ValueError(f"Preprocessing: scale_rule {self.scale_rule!r} not in {SCALE_RULES}")
        if self.value_range not in (1.0, 255.0):
            raise ValueError(f"Preprocessing: value_range must be 1.0 or 255.0, got {self.value_range}")
        if self.resize_short is not None and self.resize_short < min(self.size):
            raise ValueError(f"Preprocessing: resize_short {self.resize_short} is smaller than the crop {self.size}")

    def describe_geometry(self) -> str:
        if self.resize_short is None:
            return f"{self.interpolation} resize to {self.size[0]}x{self.size[1]}, antialias, no crop (only when the input size differs)"
        when = "always" if self.resize_when == "always" else f"only when the input is not {self.size[0]}x{self.size[1]}"
        return (f"{self.interpolation} Resize({self.resize_short}) (shorter side), antialias, then "
                f"CenterCrop({self.size[0]}x{self.size[1]}), {when}")

    def geometry(self, x: torch.Tensor) -> torch.Tensor:
        """Float (B, 3, H, W) -> (B, 3, h, w): the resize (and crop) of this recipe."""
        H, W = int(x.shape[-2]), int(x.shape[-1])
        if (H, W) == tuple(self.size) and (self.resize_short is None or self.resize_when == "size_differs"):
            return x
        if self.resize_short is None:
            return F.interpolate(x, size=self.size, mode=self.interpolation, align_corners=False, antialias=True)
        short, long = (W, H) if W <= H else (H, W)
        new_short, new_long = self.resize_short, int(self.resize_short * long / short)  # torchvision's rule
        new_h, new_w = (new_long, new_short) if W <= H else (new_short, new_long)
        if (new_h, new_w) != (H, W):
            x = F.interpolate(x, size=(new_h, new_w), mode=self.interpolation, align_corners=False, antialias=True)
        ch, cw = self.size
        top, left = int(round((new_h - ch) / 2.0)), int(round((new_w - cw) / 2.0))  # torchvision CenterCrop
        return x[..., top : top + ch, left : left + cw]

    def to_dict(self) -> dict[str, Any]:
        return {
            "size": list(self.size),
            "mean": list(self.mean) if self.mean else None,
            "std": list(self.std) if self.std else None,
            "value_range": self.value_range,
            "resize": self.describe_geometry(),
            "resize_short": self.resize_short,
            "interpolation": self.interpolation,
            "resize_when": self.resize_when,
            "scale_rule": self.scale_rule if self.value_range == 255.0 else None,
            "channels": "RGB",
            "reference": self.reference,
            "note": self.note,
        }


class PVR(nn.Module):
    """Base class: frozen, eval mode; subclasses implement ``_features(x) -> PVROutput``.

    Attributes:
        name, label: registry key and human label ("... (random init)" for random weights).
        embed_dim: C; num_prefix_tokens: leading non-patch tokens of the network (0 for CNNs);
        grid: (h, w) of the local tokens; num_tokens: h * w; num_heads: attention heads (0 for CNNs);
        has_attention: True for ViTs; random_init: weights are random (a control, not a PVR);
        weights_sha256: checksum of the loaded weight file (None for random weights);
        preprocessing: dict form of the ``Preprocessing``.
    """

    has_attention: bool = False

    def __init__(
        self,
        name: str,
        label: str,
        model: nn.Module,
        prep: Preprocessing,
        *,
        embed_dim: int,
        grid: tuple[int, int],
        num_prefix_tokens: int = 0,
        num_heads: int = 0,
        random_init: bool = False,
        weights_sha256: str | None = None,
    ) -> None:
        super().__init__()
        self.name = name
        self.label = label
        self.model = model
        self.prep = prep
        self.embed_dim = int(embed_dim)
        self.grid = (int(grid[0]), int(grid[1]))
        self.num_tokens = self.grid[0] * self.grid[1]
        self.num_prefix_tokens = int(num_prefix_tokens)
        self.num_heads = int(num_heads)
        self.random_init = bool(random_init)
        self.weights_sha256 = weights_sha256
        mean = torch.tensor(prep.mean if prep.mean else (0.0, 0.0, 0.0)).view(1, 3, 1, 1)
        std = torch.tensor(prep.std if prep.std else (1.0, 1.0, 1.0)).view(1, 3, 1, 1)
        self.register_buffer("_mean", mean, persistent=False)
        self.register_buffer("_std", std, persistent=False)
        self.requires_grad_(False)
        self.eval()

    @property
    def preprocessing(self) -> dict[str, Any]:
        return self.prep.to_dict()

    @property
    def device(self) -> torch.device:
        return self._mean.device

    def train(self, mode: bool = True) -> PVR:  # frozen: always eval (BatchNorm stats, dropout)
        return super().train(False)

    def preprocess(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 (B, H, W, 3) -> float32 (B, 3, h, w), the network's input. The only place that does this."""
        if images.dtype != torch.uint8 or images.ndim != 4 or images.shape[-1] != 3:
            raise ValueError(f"{self.name}: expected uint8 (B, H, W, 3) images, got {images.dtype} {tuple(images.shape)}")
        x = images.to(self.device, non_blocking=True).permute(0, 3, 1, 2).float()  # (B, 3, H, W) in 0..255
        x = self.prep.geometry(x)  # (B, 3, h, w)
        if self.prep.value_range != 255.0:
            x = x / 255.0
        if self.prep.mean is not None:
            x = (x - self._mean) / self._std
        return x

    @torch.inference_mode()
    def encode(self, images: torch.Tensor) -> PVROutput:
        """Features of a batch of uint8 (B, H, W, 3) images (see the module docstring)."""
        out = self._features(self.preprocess(images))
        return PVROutput(out.global_feat.float(), out.tokens.float(), None if out.attention is None else out.attention.float())

    def forward(self, images: torch.Tensor) -> PVROutput:
        return self.encode(images)

    def _features(self, x: torch.Tensor) -> PVROutput:
        raise NotImplementedError

    def extra_repr(self) -> str:
        return (
            f"name={self.name!r}, embed_dim={self.embed_dim}, grid={self.grid}, "
            f"prefix={self.num_prefix_tokens}, random_init={self.random_init}"
        )


class ViTPVR(PVR):
    """timm ViT / Eva: CLS + registers + patch tokens; attention captured from the last block.

    The last block's attention runs unfused (``fused_attn=False``) so that the softmaxed (B, heads, N, N)
    matrix passes through ``attn_drop`` (identity in eval), where a forward hook copies it.
    """

    has_attention = True

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        attn = self.model.blocks[-1].attn
        attn.fused_attn = False
        self._attn: torch.Tensor | None = None
        attn.attn_drop.register_forward_hook(self._keep_attention)

    def _keep_attention(self, module: nn.Module, inputs: Any, output: torch.Tensor) -> None:
        self._attn = output

    def _features(self, x: torch.Tensor) -> PVROutput:
        self._attn = None
        feats = self.model.forward_features(x)  # (B, P + L, C), after the final norm
        p = self.num_prefix_tokens
        if self._attn is None:
            raise RuntimeError(f"{self.name}: the attention hook did not fire")
        attn = self._attn[:, :, 0, p:]  # (B, heads, L): CLS query, patch keys
        self._attn = None
        return PVROutput(feats[:, 0], feats[:, p:], attn)


class CNNPVR(PVR):
    """timm CNN: ``forward_features`` -> (B, C, h, w); global = spatial mean, tokens = positions."""

    def _features(self, x: torch.Tensor) -> PVROutput:
        fmap = self.model.forward_features(x)  # (B, C, h, w)
        return PVROutput(fmap.mean(dim=(2, 3)), fmap.flatten(2).transpose(1, 2), None)


class ScaledInput(nn.Module):
    """R3M / VIP's own input step: 0-255 in, ``x / 255`` then ImageNet mean/std, then the ResNet.

    ``scale_rule`` is the publisher's: R3M divides always, VIP only when the batch's maximum exceeds 2
    (so a batch already in [0, 1] passes unscaled).

    Kept as part of the network (as in the publishers' ``forward``) so that the PVR's preprocessing
    hands it 0-255 values, as the publisher's code expects. The mean/std buffers are not saved.
    """

    def __init__(self, net: nn.Module, scale_rule: str = "always") -> None:
        super().__init__()
        if scale_rule not in SCALE_RULES:
            raise ValueError(f"ScaledInput: scale_rule {scale_rule!r} not in {SCALE_RULES}")
        self.net = net
        self.scale_rule = scale_rule
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward_features(self, x: torch.Tensor) -> torch.Tensor:
        # VIP: ``if torch.max(obs) > 2.0: obs = obs / 255.0`` (over the whole batch); R3M: always
        if self.scale_rule == "always" or bool(x.max() > 2.0):
            x = x / 255.0
        return self.net.forward_features((x - self.mean) / self.std)
