"""Stage: attention analysis (the paper's OOD performance predictors, Fig. 6, and Figs. 1/7).

Four steps, one function each, meeting only through files:

1. :func:`make_analysis_frames` -> ``results/analysis/frames/{task}.h5``: expert-driven rollouts in the
   evaluation layouts under every domain's scenes, plus demo-like frames (training layouts, unperturbed
   scene, domain ``demo``), with the simulator's masks and the pixel of the object of interest.
2. :func:`attention_metrics` -> ``results/analysis/metrics/{pvr}/{pooling}/{task}/seed{seed}.csv``: per
   frame, the attention of the AFA query (pooling ``afa``) or the PVR's own last-layer CLS attention
   (pooling ``pvr`` on a ViT), its mass inside the robot+object mask, its normalised entropy and the
   Jaccard index of its top-90 % mass region against the mask; averaged per domain.
3. :func:`correlations` -> ``reports/table_correlations.{csv,md}``: each metric against OOD success across
   PVRs (raw PVR, PVR+AFA, both pooled), Pearson and Spearman with bootstrap intervals.
4. the figures, drawn by :mod:`afa.analysis_figures`. :func:`sam2_iou` scores SAM2 masks against the
   simulator's per task.

Frames file layout (``N`` frames, images ``H x W``)
--------------------------------------------------
- ``images`` uint8 (N, H, W, 3) gzip; ``masks`` uint8 (N, H, W) gzip (0 scene, 1 robot, 2 object)
- ``proprio`` float32 (N, 4); ``domain`` bytes (N,) (``demo``, ``id``, ``lighting``, ``texture``);
  ``split`` bytes (N,) (``train`` for demo frames, else ``eval``); ``rollout`` int32 (N,) (= layout index
  and scene index); ``step`` int32 (N,); ``solved`` bool (N,) (the task was solved at or before this step)
- ``object_px`` float32 (N, 2): ``(x, y)`` pixel of the object of interest (projected from the simulator's
  object position; the centroid of the object mask where that is not available; NaN if neither)
- ``scene`` bytes (N,): JSON of the scene applied (``{}`` in domains ``demo`` and ``id``)
- attrs: ``task``, ``camera``, ``image_size``, ``domains`` (JSON), ``frames_per_domain``,
  ``rollouts_per_domain``, ``max_steps``, ``env_config`` (JSON), ``afa_version``.

Metrics CSV (one row per domain, plus ``ood`` = lighting + texture and ``all``)
------------------------------------------------------------------------------
``pvr, label, random_init, pooling, task, seed, domain, n_frames, attention, heads, mask_source, mass,
mass_sd, mass_robot, mass_object, entropy, entropy_sd, jaccard, jaccard_sd, mass_per_head,
entropy_per_head, note``. ``attention`` is ``afa_query``, ``pvr_cls`` or ``none``; where it is ``none``
(a CNN's global feature has no attention) the metric columns are empty and ``note`` says why.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa import __version__
from afa.attention import (
    attention_entropy,
    attention_mass,
    jaccard,
    top_mass_region,
    upsample_attention,
)
from afa.io import atomic_path, require_file

__all__ = [
    "METRICS",
    "METRIC_COLUMNS",
    "CORRELATION_COLUMNS",
    "make_analysis_frames",
    "load_frames",
    "attention_metrics",
    "frame_attention",
    "correlation_points",
    "correlations",
    "sam2_iou",
]

log = logging.getLogger(__name__)

#: The per-frame predictors (column names of the metrics CSV).
METRICS: tuple[str, ...] = ("mass", "entropy", "jaccard")
METRIC_COLUMNS: tuple[str, ...] = (
    "pvr", "label", "random_init", "pooling", "task", "seed", "domain", "n_frames", "attention", "heads",
    "mask_source", "mass", "mass_sd", "mass_robot", "mass_object", "entropy", "entropy_sd", "jaccard",
    "jaccard_sd", "mass_per_head", "entropy_per_head", "note",
)  # fmt: skip
CORRELATION_COLUMNS: tuple[str, ...] = (
    "group", "metric", "metric_domain", "success_domain", "method", "n", "rho", "lo", "hi", "p", "pvrs", "note",
)  # fmt: skip
NO_ATTENTION_NOTE = "no attention (CNN global feature)"
OOD_DOMAINS = ("lighting", "texture")
GROUPS = {"pvr": ("pvr",), "afa": ("afa",), "pooled": ("pvr", "afa")}
GROUP_LABELS = {"pvr": "raw PVR", "afa": "PVR+AFA", "pooled": "overall"}
GROUP_COLORS = {"pvr": "tab:red", "afa": "tab:blue", "pooled": "0.45"}


# ----------------------------------------------------------------------------------------------- frames
def _object_pixel(env: Any, mask: np.ndarray) -> tuple[float, float]:
    """(x, y) pixel of the object of interest: the simulator's object position through the camera.

    MetaWorld's observation holds the first object's position at [4:7]. The projection uses MuJoCo's
    pinhole model (camera looks down its -z axis, y up) and the same 180-degree turn as the image. Falls
    back to the centroid of the object mask.
    """
    size = env.cfg.image_size
    raw = getattr(env, "_raw_obs", None)
    try:
        cam = env.model.camera(env.cfg.camera).id
        rel = np.asarray(raw[4:7], dtype=np.float64) - env.data.cam_xpos[cam]
        xc = env.data.cam_xmat[cam].reshape(3, 3).T @ rel
        f = 0.5 * size / math.tan(math.radians(float(env.model.cam_fovy[cam])) / 2)
        u, v = size / 2 + f * xc[0] / -xc[2], size / 2 - f * xc[1] / -xc[2]
        if env.cfg.camera.startswith("corner"):  # rendered upside down, turned upright
            u, v = size - u, size - v
        if xc[2] < 0 and 0 <= u < size and 0 <= v < size:
            return float(u), float(v)
    except Exception:  # no privileged state exposed: use the mask
        pass
    ys, xs = np.nonzero(mask == 2)
    return (float(xs.mean()), float(ys.mean())) if len(xs) else (math.nan, math.nan)


def make_analysis_frames(
    env_cfg: Any,
    domains: Sequence[str],
    frames_per_domain: int,
    out_path: str | os.PathLike,
    rollouts_per_domain: int | None = None,
    max_steps: int = 150,
    include_demo: bool = True,
) -> None:
    """Record expert-driven frames with simulator masks under every domain's scenes.

    Rollout ``i`` of domain ``d`` uses the evaluation layout ``(task, "eval", i)`` and the scene
    ``sample_scene(d, task, 0, i)`` (the same as evaluation rollout ``i`` of seed 0); the scripted expert drives the arm, so the
    frames cover the whole task whatever the policies do. Domain ``demo`` (if ``include_demo``) replays
    training layouts ``(task, "train", i)`` in the unperturbed scene, as in the demonstrations. Frames are
    taken at evenly spaced steps of ``max_steps``.

    Args:
        env_cfg: an ``afa.envs.EnvConfig``.
        domains: evaluation domains (``afa.envs.perturb.DOMAINS``: ``id``, ``lighting``, ``texture``).
        frames_per_domain: frames kept per domain (split evenly over the rollouts).
        out_path: the HDF5 file to write (layout in the module docstring).
        rollouts_per_domain: rollouts (layouts/scenes) per domain; default ``ceil(frames_per_domain / 8)``
            (at most 8 frames of a rollout, so that few frames still cover the whole task).
        max_steps: length of each expert rollout.
        include_demo: also record domain ``demo``.
    """
    import h5py

    from afa.envs import VisuomotorEnv

    if rollouts_per_domain is None:
        rollouts_per_domain = math.ceil(frames_per_domain / 8)
    if frames_per_domain < 1 or rollouts_per_domain < 1 or max_steps < 1:
        raise ValueError("frames_per_domain, rollouts_per_domain and max_steps must be >= 1")
    all_domains = (["demo"] if include_demo else []) + [d for d in domains if d != "demo"]
    per_rollout = [
        frames_per_domain // rollouts_per_domain + (1 if r < frames_per_domain % rollouts_per_domain else 0)
        for r in range(rollouts_per_domain)
    ]
    rec: dict[str, list[Any]] = {k: [] for k in
                                 ("images", "masks", "proprio", "domain", "split", "rollout", "step", "solved",
                                  "object_px", "scene")}  # fmt: skip
    with VisuomotorEnv(env_cfg) as env:
        for domain in all_domains:
            scene_fn = None
            if domain not in ("demo", "id"):
                from afa.envs.perturb import sample_scene

                scene_fn = sample_scene
            for r, k in enumerate(per_rollout):
                if k == 0:
                    continue
                split = "train" if domain == "demo" else "eval"
                env.reset(split, r)
                scene_json = "{}"
                if scene_fn is not None:
                    scene = scene_fn(domain, env_cfg.task, 0, r)  # seed 0's scenes for every policy
                    env.apply_scene(scene)
                    scene_json = json.dumps(scene.to_dict(), sort_keys=True, default=str)
                take = set(np.unique(np.linspace(0, max_steps - 1, k).round().astype(int)).tolist())
                solved = False
                try:
                    for t in range(max_steps):
                        if t in take:
                            image, mask = env.render_with_mask()
                            rec["images"].append(image)
                            rec["masks"].append(mask)
                            rec["proprio"].append(env.proprio())
                            rec["domain"].append(domain)
                            rec["split"].append(split)
                            rec["rollout"].append(r)
                            rec["step"].append(t)
                            rec["solved"].append(solved)
                            rec["object_px"].append(_object_pixel(env, mask))
                            rec["scene"].append(scene_json)
                        _, ok = env.step(env.expert_action())
                        solved = solved or ok
                finally:
                    if scene_fn is not None:
                        env.restore_scene()
            log.info("analysis frames: %s %s: %d frames", env_cfg.task, domain, sum(per_rollout))
    H = W = int(env_cfg.image_size)
    with atomic_path(out_path) as tmp, h5py.File(tmp, "w") as f:
        n = len(rec["images"])
        f.create_dataset("images", data=np.stack(rec["images"]).astype(np.uint8), chunks=(1, H, W, 3),
                         compression="gzip")  # fmt: skip
        f.create_dataset("masks", data=np.stack(rec["masks"]).astype(np.uint8), chunks=(1, H, W),
                         compression="gzip")  # fmt: skip
        f["proprio"] = np.stack(rec["proprio"]).astype(np.float32)
        for key in ("domain", "split", "scene"):
            f.create_dataset(key, data=rec[key], dtype=h5py.string_dtype())
        f["rollout"] = np.asarray(rec["rollout"], np.int32)
        f["step"] = np.asarray(rec["step"], np.int32)
        f["solved"] = np.asarray(rec["solved"], bool)
        f["object_px"] = np.asarray(rec["object_px"], np.float32).reshape(n, 2)
        cfg = env_cfg.to_dict() if hasattr(env_cfg, "to_dict") else dict(vars(env_cfg))
        f.attrs.update(
            task=env_cfg.task, camera=env_cfg.camera, image_size=H, domains=json.dumps(all_domains),
            frames_per_domain=int(frames_per_domain), rollouts_per_domain=int(rollouts_per_domain),
            max_steps=int(max_steps), env_config=json.dumps(cfg, sort_keys=True), afa_version=__version__,
        )  # fmt: skip


def load_frames(path: str | os.PathLike) -> dict[str, Any]:
    """Read a frames file into numpy arrays (strings decoded) plus ``attrs`` (a dict)."""
    import h5py

    require_file(path, "the analysis_frames rule (afa.analysis.make_analysis_frames)")
    out: dict[str, Any] = {}
    with h5py.File(path, "r") as f:
        for key in f:
            a = f[key][()]
            if a.dtype.kind in "SO":
                a = np.array([x.decode() if isinstance(x, bytes) else str(x) for x in a])
            out[key] = a
        out["attrs"] = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    return out


# ---------------------------------------------------------------------------------------------- metrics
def _load_pvr(pvr: Any, weights_dir: str | os.PathLike, device: str) -> Any:
    if isinstance(pvr, str):
        from afa.pvr import create_pvr

        return create_pvr(pvr, weights_dir=str(weights_dir), device=device)
    return pvr  # an already built PVR (tests, benchmarks)


def frame_attention(
    pvr: Any, pooling: str, policy: Any, images: np.ndarray, proprio: np.ndarray, batch_size: int = 16
) -> tuple[np.ndarray | None, str]:
    """Token attention ``(N, heads, L)`` of every frame and its kind (``afa_query`` / ``pvr_cls`` / ``none``).

    Args:
        pvr: a built PVR (``afa.pvr.PVR`` interface).
        pooling: ``afa`` (the policy's query attention) or ``pvr`` (the PVR's own CLS attention).
        policy: the trained ``afa.policy.Policy`` (needed for ``afa``, unused for ``pvr``).
        images: ``(N, H, W, 3)`` uint8; proprio: ``(N, 4)`` float32.

    Returns:
        ``(attention or None, kind)``; ``None`` where there is no attention (a CNN's raw PVR, or a pooling
        with no query attention).
    """
    import torch

    if pooling == "pvr" and not getattr(pvr, "has_attention", False):
        return None, "none"
    if pooling not in ("pvr", "afa"):
        return None, "none"
    if pooling == "afa" and policy is None:
        raise ValueError("pooling 'afa' needs the trained policy (policy_path) for its query attention")
    out = []
    with torch.inference_mode():
        for s in range(0, len(images), batch_size):
            x = torch.from_numpy(np.ascontiguousarray(images[s : s + batch_size]))
            enc = pvr.encode(x)
            if pooling == "pvr":
                out.append(enc.attention.float().cpu().numpy())
            else:
                # the policy sees float16-rounded tokens, as at training and evaluation
                tokens = enc.tokens.half().float()
                p = torch.from_numpy(np.asarray(proprio[s : s + batch_size], np.float32))
                _, attn = policy(tokens, enc.global_feat.float(), p, return_attention=True)
                out.append(attn.float().cpu().numpy())
    return np.concatenate(out), ("pvr_cls" if pooling == "pvr" else "afa_query")


def _per_frame_metrics(
    attn: np.ndarray, masks: np.ndarray, grid: tuple[int, int], top_frac: float
) -> dict[str, np.ndarray]:
    """Per-frame metrics of (N, heads, L) attention against (N, H, W) label masks."""
    H, W = masks.shape[-2:]
    fg = np.isin(masks, (1, 2))
    mean_attn = attn.mean(axis=1)  # (N, L): the map of the mean over heads
    amap = upsample_attention(mean_attn, grid, (H, W))  # (N, H, W)
    heads_map = upsample_attention(attn, grid, (H, W))  # (N, heads, H, W)
    return {
        "mass": attention_mass(amap, fg),
        "mass_robot": attention_mass(amap, masks == 1),
        "mass_object": attention_mass(amap, masks == 2),
        "entropy": attention_entropy(mean_attn),
        "jaccard": jaccard(top_mass_region(amap, top_frac), fg),
        "mass_head": attention_mass(heads_map, fg[:, None]),  # (N, heads)
        "entropy_head": attention_entropy(attn),  # (N, heads)
    }


def _summary(values: dict[str, np.ndarray], sel: np.ndarray) -> dict[str, Any]:
    def mean(a: np.ndarray) -> float:
        a = a[sel]
        return float(np.nanmean(a)) if np.isfinite(a).any() else math.nan

    def sd(a: np.ndarray) -> float:
        a = a[sel]
        return float(np.nanstd(a, ddof=1)) if np.isfinite(a).sum() > 1 else math.nan

    return {
        "mass": mean(values["mass"]), "mass_sd": sd(values["mass"]),
        "mass_robot": mean(values["mass_robot"]), "mass_object": mean(values["mass_object"]),
        "entropy": mean(values["entropy"]), "entropy_sd": sd(values["entropy"]),
        "jaccard": mean(values["jaccard"]), "jaccard_sd": sd(values["jaccard"]),
        "mass_per_head": json.dumps([round(float(v), 5) for v in np.nanmean(values["mass_head"][sel], 0)]),
        "entropy_per_head": json.dumps([round(float(v), 5) for v in np.nanmean(values["entropy_head"][sel], 0)]),
    }  # fmt: skip


def _domain_selections(domain: np.ndarray) -> list[tuple[str, np.ndarray]]:
    present = list(dict.fromkeys(domain.tolist()))
    sels = [(d, domain == d) for d in present]
    ood = np.isin(domain, OOD_DOMAINS)
    if ood.any():
        sels.append(("ood", ood))
    sels.append(("all", np.ones(len(domain), bool)))
    return sels


def _masks_for(frames: dict[str, Any], mask_source: str, sam2_checkpoint: Any, sam2_random_init: bool) -> tuple[np.ndarray, str]:
    if mask_source == "simulator":
        return frames["masks"], "simulator"
    if mask_source == "sam2":
        from afa.sam2_masks import Sam2Segmenter, prompts_from_sim_mask

        seg = Sam2Segmenter(checkpoint=sam2_checkpoint, random_init=sam2_random_init)
        prompts = [prompts_from_sim_mask(m) for m in frames["masks"]]
        return seg.segment(frames["images"], prompts), seg.source
    raise ValueError(f"mask_source must be 'simulator' or 'sam2', got {mask_source!r}")


def attention_metrics(
    frames_path: str | os.PathLike,
    pvr_name: Any,
    pooling: str,
    policy_path_or_None: str | os.PathLike | None,
    out_csv: str | os.PathLike,
    mask_source: str = "simulator",
    sam2_checkpoint: str | os.PathLike | None = None,
    weights_dir: str | os.PathLike = "resources/weights",
    seed: int | None = None,
    top_frac: float = 0.9,
    batch_size: int = 16,
    device: str = "cpu",
    sam2_random_init: bool = False,
    out_frames_csv: str | os.PathLike | None = None,
) -> None:
    """Attention metrics of one (PVR, pooling, task, seed) on the analysis frames, per domain.

    Args:
        frames_path: ``results/analysis/frames/{task}.h5``.
        pvr_name: PVR registry key (or a built PVR object).
        pooling: ``afa`` (the trained policy's query attention, mean over heads) or ``pvr`` (the PVR's own
            last-layer CLS attention; a CNN has none and gets a row with a note). Other poolings get a row
            with a note.
        policy_path_or_None: the trained policy (required for ``afa``; for ``pvr`` optional, only used to
            fill ``seed`` and to check it was trained on this PVR).
        out_csv: the metrics CSV (columns :data:`METRIC_COLUMNS`, layout in the module docstring).
        mask_source: ``simulator`` (default, exact) or ``sam2`` (needs ``sam2_checkpoint``, the local
            SAM2.1 Hiera-T file; a missing file raises naming it).
        weights_dir: where the PVR weights live.
        seed: the policy seed for the table (taken from the checkpoint when not given).
        top_frac: mass fraction of the top region compared with the mask by the Jaccard index.
        sam2_random_init: SAM2 with random weights (plumbing tests only; ``mask_source`` says so).
        out_frames_csv: optionally also write the per-frame metrics there.
    """
    import pandas as pd

    frames = load_frames(frames_path)
    task = str(frames["attrs"]["task"])
    pvr = _load_pvr(pvr_name, weights_dir, device)
    name = pvr_name if isinstance(pvr_name, str) else getattr(pvr, "name", "pvr")
    policy = None
    if policy_path_or_None is not None:
        from afa.policy import check_features_match, load_policy

        policy, pcfg = load_policy(policy_path_or_None, map_location=device)
        check_features_match(pcfg, name, pvr.embed_dim, pvr.grid, getattr(pvr, "random_init", None),
                             getattr(pvr, "weights_sha256", None))  # fmt: skip
        if pcfg.get("pooling") not in (None, pooling):
            raise ValueError(f"{policy_path_or_None} is a '{pcfg.get('pooling')}' policy, not '{pooling}'")
        if seed is None and pcfg.get("seed") is not None:
            seed = int(pcfg["seed"])
    base = {
        "pvr": name, "label": getattr(pvr, "label", name), "random_init": bool(getattr(pvr, "random_init", False)),
        "pooling": pooling, "task": task, "seed": -1 if seed is None else int(seed),
    }  # fmt: skip
    attn, kind = frame_attention(pvr, pooling, policy, frames["images"], frames["proprio"], batch_size)
    rows: list[dict[str, Any]] = []
    sels = _domain_selections(frames["domain"])
    if attn is None:
        note = NO_ATTENTION_NOTE if pooling == "pvr" else f"no attention metric for pooling '{pooling}'"
        for d, sel in sels:
            rows.append({**base, "domain": d, "n_frames": int(sel.sum()), "attention": kind, "heads": 0,
                         "mask_source": mask_source, "note": note})  # fmt: skip
        log.info("%s/%s/%s: %s", name, pooling, task, note)
    else:
        masks, source = _masks_for(frames, mask_source, sam2_checkpoint, sam2_random_init)
        note = "SAM2 with random weights: masks are not meaningful" if "random-init" in source else ""
        values = _per_frame_metrics(attn, masks, tuple(pvr.grid), top_frac)
        for d, sel in sels:
            rows.append({**base, "domain": d, "n_frames": int(sel.sum()), "attention": kind,
                         "heads": int(attn.shape[1]), "mask_source": source, **_summary(values, sel),
                         "note": note})  # fmt: skip
        if out_frames_csv is not None:
            per = pd.DataFrame({"domain": frames["domain"], "rollout": frames["rollout"], "step": frames["step"],
                                **{k: values[k] for k in ("mass", "mass_robot", "mass_object", "entropy", "jaccard")}})
            with atomic_path(out_frames_csv) as tmp:
                per.to_csv(tmp, index=False)
    df = pd.DataFrame(rows).reindex(columns=list(METRIC_COLUMNS))
    with atomic_path(out_csv) as tmp:
        df.to_csv(tmp, index=False)


# ----------------------------------------------------------------------------------------- correlations
def _read_metrics(metric_csvs: Sequence[str | os.PathLike]) -> Any:
    import pandas as pd

    frames = [pd.read_csv(p, keep_default_na=True) for p in metric_csvs]
    if not frames:
        return pd.DataFrame(columns=list(METRIC_COLUMNS))
    return pd.concat(frames, ignore_index=True)


def correlation_points(
    metric_csvs: Sequence[str | os.PathLike],
    success_table_csv: str | os.PathLike,
    metric_domain: str = "demo",
    success_domain: str = "ood",
) -> Any:
    """One point per (PVR, pooling): metrics averaged over tasks and seeds, against success IQM.

    Returns a DataFrame with ``pvr, label, random_init, pooling, n_runs`` (metric files averaged), the
    metric means (NaN for a CNN's raw PVR: no attention) and ``success`` (the ``iqm`` of the success table
    in ``success_domain``), ``success_lo``, ``success_hi``.
    """
    import pandas as pd

    m = _read_metrics(metric_csvs)
    m = m[(m["domain"] == metric_domain) & m["pooling"].isin(["pvr", "afa"])]
    agg = {k: "mean" for k in METRICS} | {"label": "first", "random_init": "first", "task": "count"}
    pts = m.groupby(["pvr", "pooling"], as_index=False).agg(agg).rename(columns={"task": "n_runs"})
    s = pd.read_csv(require_file(success_table_csv, "the report rule (afa.report)"))
    s = s[s["domain"] == success_domain][["pvr", "pooling", "iqm", "ci_low", "ci_high"]]
    s = s.rename(columns={"iqm": "success", "ci_low": "success_lo", "ci_high": "success_hi"})
    pts = pts.merge(s, on=["pvr", "pooling"], how="inner")
    pts["random_init"] = pts["random_init"].astype(str).str.lower().isin(["true", "1"])
    return pts.sort_values(["pooling", "pvr"]).reset_index(drop=True)


def correlations(
    metric_csvs: Sequence[str | os.PathLike],
    success_table_csv: str | os.PathLike,
    out_csv: str | os.PathLike,
    out_md: str | os.PathLike,
    reps: int = 1000,
    seed: int = 0,
    metric_domains: Sequence[str] = ("demo", "id", "ood", "all"),
    success_domain: str = "ood",
    include_random_init: bool = False,
) -> Any:
    """Correlation of each attention metric with OOD success across PVRs.

    For every metric (:data:`METRICS`), frame domain it was measured on (``demo`` is what the paper used:
    the expert demonstrations), group (``pvr`` raw PVR, ``afa`` PVR+AFA, ``pooled`` both) and method
    (Pearson, Spearman): ``afa.stats.correlation`` with a pair-bootstrap interval. PVRs without attention
    (CNN raw PVR) are left out of that group; random-init controls are left out unless
    ``include_random_init``. Fewer than 3 points give NaN with a note (the default run has 1-2 PVRs).

    Writes ``out_csv`` (columns :data:`CORRELATION_COLUMNS`) and ``out_md`` (a Markdown table); returns the
    DataFrame.
    """
    import pandas as pd

    from afa.stats import correlation

    rows = []
    for md in metric_domains:
        pts = correlation_points(metric_csvs, success_table_csv, md, success_domain)
        if pts.empty:
            continue
        if not include_random_init:
            pts = pts[~pts["random_init"]]
        for group, poolings in GROUPS.items():
            g = pts[pts["pooling"].isin(poolings)]
            for metric in METRICS:
                ok = g[np.isfinite(g[metric].astype(float)) & np.isfinite(g["success"].astype(float))]
                names = ";".join(f"{r.pvr}/{r.pooling}" for r in ok.itertuples())
                for method in ("pearson", "spearman"):
                    row = {"group": group, "metric": metric, "metric_domain": md, "success_domain": success_domain,
                           "method": method, "n": len(ok), "pvrs": names, "note": ""}  # fmt: skip
                    if len(ok) < 3:
                        row |= {"rho": math.nan, "lo": math.nan, "hi": math.nan, "p": math.nan,
                                "note": f"n={len(ok)} < 3 points: correlation undefined"}  # fmt: skip
                    else:
                        r = correlation(ok[metric].to_numpy(float), ok["success"].to_numpy(float), method, reps, seed)
                        row |= {k: float(r[k]) for k in ("rho", "lo", "hi", "p")}
                        if not math.isfinite(row["rho"]):
                            row |= {"lo": math.nan, "hi": math.nan,
                                    "note": "constant metric or success: correlation undefined"}  # fmt: skip
                    rows.append(row)
    df = pd.DataFrame(rows).reindex(columns=list(CORRELATION_COLUMNS))
    with atomic_path(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text(_markdown(df))
    return df


def _fmt(v: Any, nd: int = 2) -> str:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "n/a" if not math.isfinite(f) else f"{f:.{nd}f}"


def _markdown(df: Any) -> str:
    lines = [
        "# Attention metrics vs OOD success across PVRs",
        "",
        "rho with a 95% pair-bootstrap interval; p: scipy's two-sided test of no correlation. "
        "Groups: raw PVR (its own CLS attention), PVR+AFA (the AFA query), pooled (both).",
        "",
        "| metric | frames | group | method | n | rho | 95% CI | p | note |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in df.itertuples():
        ci = f"[{_fmt(r.lo)}, {_fmt(r.hi)}]" if math.isfinite(float(r.lo)) else "n/a"
        lines.append(f"| {r.metric} | {r.metric_domain} | {GROUP_LABELS.get(r.group, r.group)} | {r.method} | "
                     f"{r.n} | {_fmt(r.rho)} | {ci} | {_fmt(r.p, 3)} | {r.note if isinstance(r.note, str) else ''} |")
    if df.empty:
        lines.append("| (no points: no metric file matched the success table) | | | | | | | | |")
    return "\n".join(lines) + "\n"




# ------------------------------------------------------------------------------------------------ SAM2
def sam2_iou(
    frames_paths: Sequence[str | os.PathLike],
    out_csv: str | os.PathLike,
    sam2_checkpoint: str | os.PathLike | None = None,
    max_frames: int = 16,
    random_init: bool = False,
) -> Any:
    """IoU of SAM2 masks (prompted from the simulator) against the simulator's, per task and label.

    Columns: ``task, label, n_frames, iou, iou_sd, sam2, note``; ``label`` is ``robot``, ``object`` or
    ``foreground``. A missing checkpoint raises naming the expected file (``random_init`` only for tests).
    """
    import pandas as pd

    from afa.sam2_masks import Sam2Segmenter, mask_iou, prompts_from_sim_mask

    seg = Sam2Segmenter(checkpoint=sam2_checkpoint, random_init=random_init)
    rows = []
    for path in frames_paths:
        fr = load_frames(path)
        sel = np.linspace(0, len(fr["images"]) - 1, min(max_frames, len(fr["images"]))).round().astype(int)
        ious = []
        for i in sel:
            pred = seg.segment_one(fr["images"][i], prompts_from_sim_mask(fr["masks"][i]))
            ious.append(mask_iou(pred, fr["masks"][i]))
        for lab in ("robot", "object", "foreground"):
            v = np.array([d[lab] for d in ious], float)
            rows.append({"task": fr["attrs"]["task"], "label": lab, "n_frames": int(np.isfinite(v).sum()),
                         "iou": float(np.nanmean(v)) if np.isfinite(v).any() else math.nan,
                         "iou_sd": float(np.nanstd(v)) if np.isfinite(v).any() else math.nan, "sam2": seg.source,
                         "note": "random weights: not a measurement" if seg.random_init else ""})  # fmt: skip
    df = pd.DataFrame(rows)
    with atomic_path(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    return df
