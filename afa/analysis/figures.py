"""Figures of the attention analysis: the paper's Fig. 5 (attention metrics vs OOD success) and Fig. 1 (heatmaps).

:func:`plot_correlations` -> ``reports/fig_correlations.pdf``; :func:`plot_attention` ->
``reports/fig_attention.pdf``. The numbers come from artifacts (metric tables, the correlation table,
frames, cached features of the frames, policies); this module only draws them.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from afa.analysis.correlations import (
    GROUP_COLORS,
    GROUP_LABELS,
    GROUPS,
    SCOPE_LABELS,
    SCOPES,
    correlation_points,
)
from afa.io import atomic_path, display_label
from afa.io import features as features_file
from afa.io.frames import load_frames
from afa.policy import NO_ATTENTION_NOTE, frame_attention, upsample_attention

__all__ = ["plot_correlations", "plot_attention"]

log = logging.getLogger(__name__)
def _trend(ax: Any, x: np.ndarray, y: np.ndarray, color: str, lw: float, ls: str = "-") -> None:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() >= 2 and np.ptp(x[ok]) > 0:
        a, b = np.polyfit(x[ok], y[ok], 1)
        xs = np.linspace(x[ok].min(), x[ok].max(), 2)
        ax.plot(xs, a * xs + b, color=color, lw=lw, ls=ls, zorder=1)


def plot_correlations(
    correlations_csv: str | os.PathLike,
    metric_csvs: Sequence[str | os.PathLike],
    success_table_csv: str | os.PathLike,
    out_pdf: str | os.PathLike,
    metric_domain: str = "demo",
    method: str = "pearson",
    success_domain: str = "ood",
    annotate: bool = True,
    *,
    has_attention: dict[str, bool],
) -> None:
    """The paper's Fig. 5: attention mass (left) and entropy (right) against OOD success across PVRs.

    Top row, the headline: the ViT PVRs only (the paper's "studied ViTs"); bottom row: every PVR (a ResNet's
    AFA query included), labelled as such. Raw PVR red, PVR+AFA blue (a thin line joins a PVR's two points),
    overall trend grey; rho of each group in the legend (from ``correlations_csv``, the table of
    :func:`afa.analysis.correlations.correlations`, same scope). ``has_attention``: per PVR, whether it is a ViT
    (:func:`afa.analysis.correlations.pvr_has_attention`). Random-init controls are drawn hollow and left out of the
    correlations. With fewer than 3 PVRs the figure says that no correlation is defined.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    all_pts = correlation_points(metric_csvs, success_table_csv, metric_domain, success_domain, has_attention)
    corr = pd.read_csv(correlations_csv)  # the table of afa.analysis.correlations.correlations
    if "scope" not in corr.columns:
        raise ValueError(f"{correlations_csv} has no 'scope' column (ViT-only vs all PVRs); rebuild it with "
                         "rule analysis_report")  # fmt: skip
    fig, axes = plt.subplots(len(SCOPES), 2, figsize=(9.0, 3.8 * len(SCOPES)), constrained_layout=True, squeeze=False)
    for row, scope in zip(axes, SCOPES):
        pts = all_pts[all_pts["vit"]] if scope == "vit" else all_pts
        for ax, metric, xlabel in zip(row, ("mass", "entropy"),
                                      ("attention mass in robot + object mask", "normalised attention entropy")):
            _correlation_panel(ax, pts, corr[corr["scope"] == scope], metric, xlabel, metric_domain, method,
                               success_domain, annotate)  # fmt: skip
            ax.set_title(SCOPE_LABELS[scope] + ("" if scope == "vit" else " (not in the paper)"), fontsize=8.5)
    cnn = all_pts[(all_pts["source"] == "pvr") & ~np.isfinite(all_pts["mass"].astype(float))]
    note = f"; raw PVR without attention, not drawn: {', '.join(cnn['label'].astype(str))}" if len(cnn) else ""
    fig.suptitle(f"Fig. 5: attention on '{metric_domain}' frames vs {success_domain.upper()} success{note}", fontsize=9)
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def _correlation_panel(ax: Any, pts: Any, corr: Any, metric: str, xlabel: str, metric_domain: str, method: str,
                       success_domain: str, annotate: bool) -> None:
    """One panel of Fig. 5: the points of one scope, one metric."""
    real = pts[~pts["random_init"]]
    for _, g in real.groupby("pvr"):  # join raw and AFA of the same PVR
        if len(g) == 2 and np.isfinite(g[metric].astype(float)).all():
            ax.plot(g[metric], g["success"], color="0.8", lw=0.6, zorder=0)
    for group in ("pvr", "afa", "pooled"):
        g_all = pts[pts["source"].isin(GROUPS[group])]
        g = g_all[~g_all["random_init"]]
        x, y = g[metric].to_numpy(float), g["success"].to_numpy(float)
        n = int((np.isfinite(x) & np.isfinite(y)).sum())
        sel = corr[(corr.group == group) & (corr.metric == metric) & (corr.metric_domain == metric_domain)
                   & (corr.method == method)]  # fmt: skip
        rho = float(sel["rho"].iloc[0]) if len(sel) else math.nan
        sym = "r" if method == "pearson" else "\u03c1s"
        rho_txt = f"{sym} = {rho:.2f}" if math.isfinite(rho) else f"{sym} n/a (n={n})"
        color = GROUP_COLORS[group]
        if group == "pooled":
            _trend(ax, x, y, color, 2.0, "--")
            ax.plot([], [], color=color, lw=2.0, ls="--", label=f"{GROUP_LABELS[group]}: {rho_txt}")
            continue
        _trend(ax, x, y, color, 1.2)
        ax.scatter(x, y, s=28, color=color, edgecolor="k", lw=0.4, zorder=3,
                   label=f"{GROUP_LABELS[group]} ({n}): {rho_txt}")  # fmt: skip
        ctrl = g_all[g_all["random_init"]]
        if len(ctrl):
            ax.scatter(ctrl[metric], ctrl["success"], s=28, facecolor="none", edgecolor=color, lw=1.0,
                       zorder=3, label=f"{GROUP_LABELS[group]} random-init control")  # fmt: skip
        if annotate:
            for r in g_all.itertuples():
                if math.isfinite(float(getattr(r, metric))):
                    ax.annotate(str(r.label), (getattr(r, metric), r.success), fontsize=5.5,
                                xytext=(3, 2), textcoords="offset points", color="0.25")  # fmt: skip
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"{success_domain.upper()} success (IQM)")
    ax.grid(alpha=0.3, lw=0.5)
    ax.legend(fontsize=6.5, loc="best", framealpha=0.85)
    n_pvrs = pts.loc[~pts["random_init"], "pvr"].nunique()
    if n_pvrs < 3:
        ax.text(0.5, 0.5, f"{n_pvrs} PVR(s) with attention and success:\nno correlation defined (needs >= 3)",
                transform=ax.transAxes, ha="center", va="center", fontsize=8, color="0.35",
                bbox=dict(fc="white", ec="0.7", alpha=0.8))  # fmt: skip
    if pts.empty or not np.isfinite(pts[metric].astype(float)).any():
        ax.set_xlim(0, 1)


def _pick_frames(frames: dict[str, Any], domains: Sequence[str] | None, per_domain: int) -> list[int]:
    """Frames of the first rollout of each domain, spread over the task (away from its first step)."""
    present = list(dict.fromkeys(frames["domain"].tolist()))
    wanted = [d for d in (domains or present) if d in present]
    idx: list[int] = []
    for d in wanted:
        in_d = frames["domain"] == d
        cand = np.nonzero(in_d & (frames["rollout"] == frames["rollout"][in_d].min()))[0]
        steps = frames["step"][cand].astype(float)
        for q in np.arange(1, per_domain + 1) / (per_domain + 1) + 0.1:  # 0.6 of the rollout for one frame
            idx.append(int(cand[np.argmin(np.abs(steps - q * steps.max()))]))
    return idx


def fig1_pair(frames: dict[str, Any]) -> tuple[int, int] | None:
    """The paper's Fig. 1 pair: indices of the same frame without and with distractors, or None.

    Rollout ``r`` of domain ``distractors`` shares its layout, expert trajectory and step with rollout ``r``
    of ``id`` (distractors are render-only), so the two frames differ only by the distractors. Among the
    matching pairs, the one whose distractor mask covers the most pixels is chosen.
    """
    dom = frames["domain"]
    if not ((dom == "id").any() and (dom == "distractors").any()):
        return None
    dmask = frames.get("distractors")
    best, best_px = None, -1
    for j in np.nonzero(dom == "distractors")[0]:
        same = np.nonzero((dom == "id") & (frames["rollout"] == frames["rollout"][j]) & (frames["step"] == frames["step"][j]))[0]
        if not len(same):
            continue
        px = int(dmask[j].sum()) if dmask is not None else 0
        if px > best_px:
            best, best_px = (int(same[0]), int(j)), px
    return best


def _policy_index(policy_paths: Sequence[str | os.PathLike]) -> dict[tuple[str, str], str]:
    """(pvr, task) -> path of the first policy with a learned query (read from the checkpoints' configs)."""
    from afa.io.checkpoint import read_checkpoint
    from afa.policy.pooling import get_pooling

    index: dict[tuple[str, str], str] = {}
    for p in policy_paths:
        _, cfg = read_checkpoint(p)
        if get_pooling(cfg["pooling"]).attention_source == "query":
            index.setdefault((str(cfg.get("pvr")), str(cfg.get("task"))), str(p))
    return index


def _attention_rows(feature_paths: Sequence[str | os.PathLike], pol: dict[tuple[str, str], str], task: str,
                    idx: list[int], proprio: np.ndarray) -> list[tuple[str, np.ndarray | None, Any, str]]:
    """Per PVR: its own CLS attention and its AFA policy's query attention on the chosen frames."""
    from afa.policy import load_policy

    rows: list[tuple[str, np.ndarray | None, Any, str]] = []
    for path in feature_paths:
        feats = features_file.load_features(path)
        if feats.attrs.get("task") != task:
            continue
        sub = features_file.FeatureSet(feats.global_feat[idx], feats.tokens[idx],
                                       None if feats.attention is None else feats.attention[idx],
                                       feats.episode[idx], feats.step[idx], feats.attrs)  # fmt: skip
        label = display_label(feats.attrs.get("label", feats.pvr), feats.random_init)
        rows.append((label, frame_attention(sub, "pvr", None, proprio), feats.grid, NO_ATTENTION_NOTE))
        attn, why = None, f"no AFA policy of {feats.pvr} on {task}"
        if (feats.pvr, task) in pol:
            policy, _ = load_policy(pol[(feats.pvr, task)])
            attn = frame_attention(sub, "query", policy, proprio)
        rows.append((f"{label} + AFA", attn, feats.grid, why))
    return rows


def _task_frames(
    frames_paths: Sequence[str | os.PathLike], pol: dict[tuple[str, str], Any], task: str | None
) -> tuple[str, dict[str, Any]]:
    """The task of Fig. 1 (``task``, else the first frames file with an AFA policy) and its frames."""
    by_task = {str(fr["attrs"]["task"]): fr for fr in (load_frames(p) for p in frames_paths)}
    if not by_task:
        raise ValueError("plot_attention: no frames file given")
    if task is None:
        task = next((t for t in by_task if any(k[1] == t for k in pol)), next(iter(by_task)))
    if task not in by_task:
        raise ValueError(f"plot_attention: no frames of task {task!r} among {sorted(by_task)}")
    return task, by_task[task]


def _columns(frames: dict[str, Any], task: str, domains: Sequence[str] | None, frames_per_domain: int,
             with_fig1: bool) -> tuple[list[int], list[str]]:  # fmt: skip
    """The frames of the columns and their titles: per domain, then the Fig. 1 pair (without, with distractors)."""
    idx = _pick_frames(frames, domains, frames_per_domain)
    if not idx:
        raise ValueError(f"frames of {task} have no domain among {domains}")
    titles = [f"{frames['domain'][i]} (rollout {frames['rollout'][i]}, step {frames['step'][i]})" for i in idx]
    pair = fig1_pair(frames) if with_fig1 else None
    if pair is not None:
        idx += list(pair)
        step = f"rollout {frames['rollout'][pair[0]]}, step {frames['step'][pair[0]]}"
        titles += [f"Fig. 1: without distractors\n({step})", f"Fig. 1: with distractors\n({step})"]
    return idx, titles


def _attention_panel(ax: Any, image: np.ndarray, row: tuple[str, Any, Any, str], j: int, first: bool) -> None:
    """One heatmap panel: the attention of one row on column ``j``'s frame, or why there is none."""
    label, attn, grid, why = row
    if attn is None:
        ax.imshow(image, alpha=0.35)
        ax.text(0.5, 0.5, why.replace(" (", "\n(").replace(" on ", "\non "), transform=ax.transAxes,
                ha="center", va="center", fontsize=5.5, clip_on=True)  # fmt: skip
    else:
        heat = upsample_attention(attn[j].mean(0), grid, image.shape[:2], mode="bilinear")
        ax.imshow(image.mean(-1), cmap="gray")
        ax.imshow(heat / max(heat.max(), 1e-12), cmap="jet", alpha=0.55, vmin=0, vmax=1)
    if first:
        ax.set_ylabel(label.replace(" (random init)", "\n(random init)"), fontsize=6)


def _draw_attention_panels(axes: Any, frames: dict[str, Any], idx: list[int], titles: list[str],
                           rows: list[tuple[str, Any, Any, str]]) -> None:  # fmt: skip
    """Fill the grid: the frame row, then one heatmap row per entry of ``rows``; distractors and object marked."""
    from matplotlib.patches import Circle

    dmask = frames.get("distractors")
    images = frames["images"][idx]
    W = images.shape[2]
    for j, i in enumerate(idx):
        x, y = frames["object_px"][i]
        for r in range(1 + len(rows)):
            ax = axes[r, j]
            ax.set_xticks([]), ax.set_yticks([])
            if r == 0:
                ax.imshow(images[j])
                ax.set_title(titles[j], fontsize=6.5)
                if j == 0:
                    ax.set_ylabel("frame", fontsize=7)
            else:
                _attention_panel(ax, images[j], rows[r - 1], j, j == 0)
            if dmask is not None and dmask[i].any():
                ax.contour(dmask[i].astype(float), levels=[0.5], colors="magenta", linewidths=0.7)
            if np.isfinite(x) and np.isfinite(y):
                ax.add_patch(Circle((x, y), radius=0.09 * W, fill=False, ec="lime", lw=1.3))


def plot_attention(
    frames_paths: Sequence[str | os.PathLike],
    feature_paths: Sequence[str | os.PathLike],
    policy_paths: Sequence[str | os.PathLike],
    out_pdf: str | os.PathLike,
    task: str | None = None,
    domains: Sequence[str] | None = ("id", "lighting", "texture"),
    frames_per_domain: int = 1,
    max_pvrs: int = 6,
    with_fig1: bool = True,
) -> None:
    """The paper's Fig. 1 (in simulation): frames of every domain and the attention heatmaps of PVR vs PVR+AFA.

    With ``with_fig1`` and frames of both ``id`` and ``distractors``, two more columns give the Fig. 1
    analogue: the same frame (same rollout, layout and step, :func:`fig1_pair`) without and with
    distractors, the distractors outlined in magenta.

    One task (``task``, else the first frames file with an AFA policy). Columns: frames (mid-rollout, first
    rollout of each domain); rows: the frame with the object of interest circled green, then per PVR (at
    most ``max_pvrs``) its own last-layer CLS attention ("no attention" for a CNN) and the AFA query's
    attention (mean over heads) of its ``afa`` policy on that task. Everything is read from artifacts: the
    frames, the PVRs' cached features of the frames (tokens and CLS attention) and the policies. Heatmaps
    are bilinearly upsampled (mass preserving) and scaled to their maximum per panel.

    Args:
        frames_paths: ``results/analysis/frames/{task}.h5`` files.
        feature_paths: ``results/analysis/features/{pvr}/{task}.h5`` (the order of the rows).
        policy_paths: policies with a learned query (matched to PVR and task through their configs); may be
            empty, then the AFA rows say so.
        out_pdf: the figure.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pol = _policy_index(list(policy_paths))
    task, frames = _task_frames(frames_paths, pol, task)
    idx, titles = _columns(frames, task, domains, frames_per_domain, with_fig1)
    rows = _attention_rows(list(feature_paths), pol, task, idx, frames["proprio"][idx])[: 2 * max_pvrs]
    n = len(idx)
    fig, axes = plt.subplots(1 + len(rows), n, figsize=(1.7 * n + 0.4, 1.7 * (1 + len(rows)) + 0.3),
                             squeeze=False, constrained_layout=True)  # fmt: skip
    _draw_attention_panels(axes, frames, idx, titles, rows)
    fig.suptitle(f"Fig. 1 (simulation), {task}: PVR attention (CLS, last layer) vs PVR + AFA (query, mean over heads)\n"
                 "object of interest circled green, distractors outlined magenta", fontsize=7)  # fmt: skip
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp, dpi=200)
    plt.close(fig)
