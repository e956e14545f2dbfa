"""Publisher key layouts -> the state_dict of the architecture the registry builds (``afa.pvr.zoo``).

The ``map_*`` functions turn a publisher's checkpoint (as the publisher wrote it: wrappers, prefixes,
heads) into our state_dict. They return a ``Mapped`` dict that also carries every checkpoint key they
dropped on the way (heads, decoders, the momentum encoder, a masked bias), under the name the key had
when it was dropped. ``check_drops`` then holds the drops against the manifest entry: each dropped key
must match one of its ``drop`` patterns (``re.search``), and a key matching a ``drop_zero`` pattern
must hold zeros (DINOv3's ``qkv.bias``, after its ``bias_mask``), or the load stops naming the keys.
Wrapper entries other than the one read (``optimizer``, ``args``, a DINO ``student``) are not keys of
the state_dict and are not counted. ``load_into`` is the strict load that follows.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any

import torch

__all__ = ["Mapped", "KeyMapError", "map_timm_vit", "map_resnet_torchvision", "map_moco", "map_wrapped_convnet",
           "map_mmaction_resnet", "map_lukemelas_efficientnet", "check_drops", "load_into"]


class KeyMapError(RuntimeError):
    """A checkpoint that does not map onto the architecture: missing, unexpected or wrongly dropped keys."""


class Mapped(dict):
    """A mapped state_dict plus ``dropped``: the checkpoint keys the key map left out (name -> value)."""

    def __init__(self, items: Mapping[str, Any] | Iterable = (), dropped: Mapping[str, Any] | None = None):
        super().__init__(items)
        self.dropped: dict[str, Any] = dict(dropped or {})


def _dropped(sd: Mapping[str, Any]) -> dict[str, Any]:
    return getattr(sd, "dropped", {})


def _unwrap(ckpt: Mapping[str, Any], *keys: str) -> Mapping[str, Any]:
    """Descend into the first wrapper key present (e.g. 'model', 'state_dict', 'teacher')."""
    for k in keys:
        if k in ckpt and isinstance(ckpt[k], Mapping):
            return ckpt[k]
    return ckpt


def _strip(sd: Mapping[str, Any], prefix: str, keep_only: bool = True) -> Mapped:
    """Remove ``prefix`` from keys; with ``keep_only`` drop (and record) keys that lack it."""
    if not keep_only:
        return Mapped({k.removeprefix(prefix): v for k, v in sd.items()}, _dropped(sd))
    kept = {k[len(prefix) :]: v for k, v in sd.items() if k.startswith(prefix)}
    gone = {k: v for k, v in sd.items() if not k.startswith(prefix)}
    return Mapped(kept, {**_dropped(sd), **gone})


def _drop(sd: Mapping[str, Any], *patterns: str) -> Mapped:
    rx = re.compile("|".join(patterns))
    kept = {k: v for k, v in sd.items() if not rx.match(k)}
    return Mapped(kept, {**_dropped(sd), **{k: v for k, v in sd.items() if rx.match(k)}})


# what timm's Eva filter skips in Meta's DINOv3 files (rope periods, k-bias masks, the pretraining mask
# token, distillation projectors); dropped here so that they are recorded, not skipped unseen
_DINOV3_SKIPS = (r".*rope(?!\.freqs$)", r".*\.periods$", r".*\.bias_mask$", r"mask_token$", r"projectors\.",
                 r"local_cls_norm")
# open_clip text tower (everything outside `visual.`), which timm's filter ignores
_OPEN_CLIP_TEXT = r"(?!visual\.)"


def map_timm_vit(ckpt: Mapping[str, Any], model: torch.nn.Module) -> Mapped:
    """timm / hub layout (also Meta's MAE, DINO, DINOv2, iBOT backbones, which use the same names).

    Unwraps ``{'model': ...}`` / ``{'state_dict': ...}`` / ``{'teacher': ...}``, strips ``module.`` and
    ``backbone.``, drops heads / decoders / mask tokens, then runs timm's own checkpoint filter of the
    model's family (which converts DINOv3 / open_clip layouts; a position table of another size is
    resampled by it, DINOv2's 37 x 37 table is kept whole: see ``afa.pvr.dinov2``).
    """
    sd = _strip(_unwrap(ckpt, "model", "state_dict", "teacher"), "module.", keep_only=False)
    if any(k.startswith("backbone.") for k in sd):
        sd = _strip(sd, "backbone.")
    if any(k.startswith("visual.") for k in sd):
        sd = _drop(sd, _OPEN_CLIP_TEXT)
    sd = _drop(sd, r"head\.", r"decoder", r"mask_token$", r"masked_embed$", r"fc_norm\.")
    from timm.models import eva, vision_transformer

    if isinstance(model, eva.Eva):
        if "storage_tokens" in sd:  # Meta's own DINOv3 file
            sd = _drop(sd, *_DINOV3_SKIPS)
            if "blocks.0.attn.q_bias" not in dict(model.named_parameters()):
                sd = _drop(sd, r"blocks\.\d+\.attn\.qkv\.bias$")
        filtered = eva.checkpoint_filter_fn(sd, model)
    else:
        # DINOv2's table stays whole (the model interpolates it at every forward); timm's filter would
        # resample it once to the model's grid
        whole = {"pos_embed": sd.pop("pos_embed")} if getattr(model, "keeps_whole_pos_embed", False) else {}
        filtered = {**vision_transformer.checkpoint_filter_fn(sd, model), **whole}
    sd = Mapped(filtered, _dropped(sd))
    # timm's filter turns OpenCLIP's `visual.proj` (768 -> 512 image projection) into `head.*`: our
    # towers have no head (num_classes=0), so heads are dropped after the filter as well as before
    if not any(k.startswith("head.") for k in model.state_dict()):
        sd = _drop(sd, r"head\.")
    return sd


def map_resnet_torchvision(ckpt: Mapping[str, Any], model: torch.nn.Module) -> Mapped:
    """torchvision-named ResNet (VICRegL, DenseCL's extracted backbone, SwAV after ``module.``)."""
    sd = _strip(_unwrap(ckpt, "state_dict", "model"), "module.", keep_only=False)
    if any(k.startswith("backbone.") for k in sd):
        sd = _strip(sd, "backbone.")
    return _drop(sd, r"fc\.", r"projection_head\.", r"prototypes\.")


def map_moco(ckpt: Mapping[str, Any], model: torch.nn.Module) -> Mapped:
    """MoCo v2 ``{'state_dict': {'module.encoder_q.*', 'module.encoder_k.*', 'module.queue'}}``."""
    return _drop(_strip(_unwrap(ckpt, "state_dict"), "module.encoder_q."), r"fc\.")


def map_wrapped_convnet(key: str):
    """R3M ``{'r3m': {'module.convnet.*', 'module.lang_*'}}`` / VIP ``{'vip': {'module.convnet.*'}}``."""

    def fn(ckpt: Mapping[str, Any], model: torch.nn.Module) -> Mapped:
        return _drop(_strip(_unwrap(ckpt, key), "module.convnet."), r"fc\.")

    fn.__doc__ = f"{key}: strip the DataParallel + wrapper prefix 'module.convnet.', drop the fc head"
    return fn


_MM_CONV = re.compile(r"^(.*?)conv(\d)\.(conv|bn)\.(.*)$")
_MM_DOWN = re.compile(r"^(.*?)downsample\.(conv|bn)\.(.*)$")


def map_mmaction_resnet(ckpt: Mapping[str, Any], model: torch.nn.Module) -> Mapped:
    """mmcv / mmaction2 ResNet (VFS): ``state_dict`` with ``backbone.`` and ConvModule names.

    ``conv1.conv`` -> ``conv1``, ``conv1.bn`` -> ``bn1`` (stem and every bottleneck conv),
    ``downsample.conv`` / ``downsample.bn`` -> ``downsample.0`` / ``downsample.1``.
    """
    sd = _strip(_unwrap(ckpt, "state_dict"), "backbone.")
    out = Mapped(dropped=sd.dropped)
    for k, v in sd.items():
        if m := _MM_DOWN.match(k):
            k = f"{m[1]}downsample.{0 if m[2] == 'conv' else 1}.{m[3]}"
        elif m := _MM_CONV.match(k):
            k = f"{m[1]}{'conv' if m[3] == 'conv' else 'bn'}{m[2]}.{m[4]}"
        out[k] = v
    return out


def map_lukemelas_efficientnet(ckpt: Mapping[str, Any], model: torch.nn.Module) -> Mapped:
    """lukemelas ``efficientnet_pytorch`` names (``_conv_stem``, ``_blocks.N.*``, ``_fc``) onto timm.

    The two implementations register their tensors in the same order, so keys are paired in order;
    every pair is checked for matching shape and kind (weight/bias/running stat).
    """
    src = list(_unwrap(ckpt, "state_dict").items())
    dst = list(model.state_dict().items())
    if len(src) != len(dst):
        raise KeyMapError(f"EfficientNet checkpoint has {len(src)} tensors, the model {len(dst)}")
    out = Mapped()
    for (ks, v), (kd, ref) in zip(src, dst):
        if tuple(v.shape) != tuple(ref.shape) or ks.rsplit(".", 1)[-1] != kd.rsplit(".", 1)[-1]:
            raise KeyMapError(f"cannot map {ks} {tuple(v.shape)} onto {kd} {tuple(ref.shape)}")
        out[kd] = v
    return out


def _short(keys: list[str]) -> str:
    return f"{keys[:8]}{f' (+{len(keys) - 8} more)' if len(keys) > 8 else ''}"


def check_drops(sd: Mapping[str, Any], name: str, drop: Iterable[str] = (), drop_zero: Iterable[str] = ()) -> None:
    """Every key the key map dropped must match a ``drop`` pattern; ``drop_zero`` ones must hold zeros.

    A DINOv3 ``qkv.bias`` counts as zero when ``bias * bias_mask`` is (the mask is what DINOv3's
    ``LinearKMaskedBias`` multiplies by), so a k-bias the publisher masks out does not matter.
    """
    dropped = _dropped(sd)
    drop, drop_zero = tuple(drop), tuple(drop_zero)
    unlisted = sorted(k for k in dropped if not any(re.search(p, k) for p in (*drop, *drop_zero)))
    if unlisted:
        raise KeyMapError(
            f"weights of {name!r}: the key map dropped {len(unlisted)} keys that the manifest entry's `drop` "
            f"patterns {list(drop)} do not list: {_short(unlisted)}. If they are not part of the backbone, add "
            "a pattern to the entry's `drop` in resources/weights/manifest.yaml; otherwise the file's layout "
            "is not the one the key map expects."
        )
    nonzero = []
    for k, v in dropped.items():
        if any(re.search(p, k) for p in drop_zero) and isinstance(v, torch.Tensor):
            mask = dropped.get(f"{k}_mask")
            eff = v.float() * mask.float() if isinstance(mask, torch.Tensor) else v.float()
            if not bool(torch.all(eff == 0)):
                nonzero.append(k)
    if nonzero:
        raise KeyMapError(
            f"weights of {name!r}: the manifest says {list(drop_zero)} are zero, and the architecture has no "
            f"place for them, but the file holds non-zero values in {_short(sorted(nonzero))}. Dropping them "
            "would change the features: use an architecture with these parameters (e.g. timm's *_qkvb variant)."
        )


def load_into(model: torch.nn.Module, sd: Mapping[str, Any], name: str) -> None:
    """Strict load: every parameter/buffer of the model must come from the checkpoint, nothing left over."""
    missing, unexpected = model.load_state_dict(dict(sd), strict=False)
    # non-persistent / derived buffers are not in state_dict(), so strict=False only hides real problems
    if missing or unexpected:
        raise KeyMapError(f"weights of {name!r} do not fit the architecture: missing {_short(missing)}, "
                          f"unexpected {_short(unexpected)}")
