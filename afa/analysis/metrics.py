"""Stage ``attention_metrics``: the paper's OOD performance predictors, measured on the analysis frames.

Inputs are artifacts only: the analysis frames (:mod:`afa.io.frames`: domains, proprioception), their masks
(:mod:`afa.io.masks`, simulator or SAM2) and the PVR's cached features of those frames
(:mod:`afa.io.features`: tokens and, for ViTs, the CLS attention), plus the trained policy. No PVR is
built here. Per frame, the attention named by the pooling's ``attention_source`` (the PVR's own CLS
attention for ``global``, the learned query for ``afa``; none for ``ss``/``tl``): its mass inside the
robot+object mask, its mass on distractor pixels (attention captured by things that do not matter), its normalised entropy and the Jaccard index of its top-90 % mass region against the
mask; averaged per domain into :mod:`afa.io.metrics` rows.
"""

from __future__ import annotations

import json
import logging
import math
import os
from typing import Any

import numpy as np

from afa.analysis.attention import attention_entropy, attention_mass, jaccard, top_mass_region
from afa.io import features as features_file
from afa.io import frames as frames_file
from afa.io import masks as masks_file
from afa.io import metrics as metrics_file
from afa.io.common import atomic_path, display_label
from afa.policy import NO_ATTENTION_NOTE, frame_attention, upsample_attention

__all__ = ["OOD_DOMAINS", "attention_metrics"]

log = logging.getLogger(__name__)

#: The paper's out-of-domain families (the ``ood`` rows pool them).
OOD_DOMAINS = ("lighting", "texture")


def _per_frame_metrics(attn: np.ndarray, masks: np.ndarray, grid: tuple[int, int], top_frac: float,
                       distractors: np.ndarray) -> dict[str, np.ndarray]:  # fmt: skip
    """Per-frame metrics of (N, heads, L) attention against (N, H, W) label masks and distractor masks.

    ``mass_distractors`` is NaN on a frame without distractor pixels (mass on nothing is not 0 % captured).
    """
    H, W = masks.shape[-2:]
    fg = np.isin(masks, (1, 2))
    mean_attn = attn.mean(axis=1)  # (N, L): the map of the mean over heads
    amap = upsample_attention(mean_attn, grid, (H, W))  # (N, H, W)
    heads_map = upsample_attention(attn, grid, (H, W))  # (N, heads, H, W)
    return {
        "mass": attention_mass(amap, fg), "mass_robot": attention_mass(amap, masks == 1),
        "mass_object": attention_mass(amap, masks == 2),
        "mass_distractors": np.where(distractors.any(axis=(-2, -1)), attention_mass(amap, distractors), np.nan),
        "entropy": attention_entropy(mean_attn),
        "jaccard": jaccard(top_mass_region(amap, top_frac), fg),
        "mass_head": attention_mass(heads_map, fg[:, None]), "entropy_head": attention_entropy(attn),  # (N, heads)
    }  # fmt: skip


def _summary(values: dict[str, np.ndarray], sel: np.ndarray) -> dict[str, Any]:
    def mean(a: np.ndarray) -> float:
        a = a[sel]
        return float(np.nanmean(a)) if np.isfinite(a).any() else math.nan

    def sd(a: np.ndarray) -> float:
        a = a[sel]
        return float(np.nanstd(a, ddof=1)) if np.isfinite(a).sum() > 1 else math.nan

    per_head = lambda k: json.dumps([round(float(v), 5) for v in np.nanmean(values[k][sel], 0)])  # noqa: E731
    return {
        "mass": mean(values["mass"]), "mass_sd": sd(values["mass"]), "mass_robot": mean(values["mass_robot"]),
        "mass_object": mean(values["mass_object"]), "mass_distractors": mean(values["mass_distractors"]),
        "entropy": mean(values["entropy"]),
        "entropy_sd": sd(values["entropy"]), "jaccard": mean(values["jaccard"]), "jaccard_sd": sd(values["jaccard"]),
        "mass_per_head": per_head("mass_head"), "entropy_per_head": per_head("entropy_head"),
    }  # fmt: skip


def _domain_selections(domain: np.ndarray) -> list[tuple[str, np.ndarray]]:
    sels = [(d, domain == d) for d in dict.fromkeys(domain.tolist())]
    ood = np.isin(domain, OOD_DOMAINS)
    if ood.any():
        sels.append(("ood", ood))
    return sels + [("all", np.ones(len(domain), bool))]


def _checked_policy(policy_path: str | os.PathLike | None, feats: Any, pooling: str) -> tuple[Any, int]:
    """The trained policy and its seed, checked against the features and the pooling; ``(None, -1)`` if none."""
    if policy_path is None:
        return None, -1
    from afa.policy import check_features_match, load_policy
    from afa.policy.pooling import get_pooling

    policy, pcfg = load_policy(policy_path)
    check_features_match(pcfg, feats.pvr, int(feats.global_feat.shape[1]), feats.grid, feats.random_init,
                         feats.attrs.get("weights_sha256"))  # fmt: skip
    if get_pooling(pcfg["pooling"]).name != get_pooling(pooling).name:
        raise ValueError(f"{policy_path} is a '{pcfg['pooling']}' policy, not '{pooling}'")
    return policy, int(pcfg.get("seed", -1))


def _write_frames_csv(
    out_frames_csv: str | os.PathLike, fr: dict[str, Any], values: dict[str, np.ndarray]
) -> None:
    """The per-frame metrics table (one row per analysis frame), written atomically."""
    import pandas as pd

    per = pd.DataFrame({"domain": fr["domain"], "rollout": fr["rollout"], "step": fr["step"],
                        **{k: values[k] for k in ("mass", "mass_robot", "mass_object", "mass_distractors", "entropy",
                                                 "jaccard")}})  # fmt: skip
    with atomic_path(out_frames_csv) as tmp:
        per.to_csv(tmp, index=False)


def attention_metrics(
    frames_path: str | os.PathLike,
    features_path: str | os.PathLike,
    masks_path: str | os.PathLike,
    pooling: str,
    policy_path: str | os.PathLike | None,
    out_csv: str | os.PathLike,
    top_frac: float = 0.9,
    out_frames_csv: str | os.PathLike | None = None,
) -> None:
    """Attention metrics of one (PVR, pooling, task, seed) on the analysis frames, per domain.

    Args:
        frames_path: ``results/analysis/frames/{task}.h5``; features_path: the PVR's cache of those frames
            (``results/analysis/features/{pvr}/{task}.h5``); masks_path: ``results/analysis/masks/{source}/{task}.h5``.
        pooling: registry key; its ``attention_source`` says which attention is measured.
        policy_path: the trained policy (required for a learned query; otherwise only fills ``seed`` and is
            checked against the PVR).
        out_csv: the metrics table (:mod:`afa.io.metrics`). out_frames_csv: optionally the per-frame metrics.
    """
    from afa.policy.pooling import get_pooling

    fr = frames_file.load_frames(frames_path, fields=("proprio", "domain", "rollout", "step"))
    source = get_pooling(pooling).attention_source
    feats = features_file.load_features(features_path, tokens=source == "query")
    if len(feats) != len(fr["domain"]):
        raise ValueError(f"{features_path} has {len(feats)} frames, {frames_path} has {len(fr['domain'])}; "
                         "rebuild the features of these frames")  # fmt: skip
    policy, seed = _checked_policy(policy_path, feats, pooling)
    base = {"pvr": feats.pvr, "label": display_label(feats.attrs.get("label", feats.pvr), feats.random_init),
            "random_init": feats.random_init, "pooling": pooling, "task": str(fr["attrs"]["task"]), "seed": seed}  # fmt: skip
    attn = frame_attention(feats, source, policy, fr["proprio"])
    sels = _domain_selections(fr["domain"])
    if attn is None:
        note = NO_ATTENTION_NOTE if source == "pvr" else f"no attention metric for pooling '{pooling}'"
        rows = [{**base, "domain": d, "n_frames": int(sel.sum()), "attention": "none", "heads": 0, "note": note}
                for d, sel in sels]  # fmt: skip
        log.info("%s/%s/%s: %s", feats.pvr, pooling, base["task"], note)
    else:
        ms = masks_file.load_masks(masks_path)
        values = _per_frame_metrics(attn, ms.masks, feats.grid, top_frac, ms.distractors)
        rows = [{**base, "domain": d, "n_frames": int(sel.sum()), "attention": source, "heads": int(attn.shape[1]),
                 "mask_source": ms.sam2 or ms.source, **_summary(values, sel), "note": ms.note} for d, sel in sels]  # fmt: skip
        if out_frames_csv is not None:
            _write_frames_csv(out_frames_csv, fr, values)
    metrics_file.write_metrics(out_csv, rows)
