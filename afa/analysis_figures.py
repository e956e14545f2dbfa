"""Figures of the attention analysis: Fig. 6 (attention metrics vs OOD success) and Figs. 1/7 (heatmaps).

:func:`plot_correlations` -> ``reports/fig_correlations.pdf``; :func:`plot_attention` ->
``reports/fig_attention.pdf``. The numbers come from :mod:`afa.analysis` (metrics CSVs, frames files,
the correlation table); this module only draws them.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa.analysis import (
    GROUP_COLORS,
    GROUP_LABELS,
    GROUPS,
    NO_ATTENTION_NOTE,
    _load_pvr,
    correlation_points,
    frame_attention,
    load_frames,
)
from afa.attention import upsample_attention
from afa.io import atomic_path

__all__ = ["plot_correlations", "plot_attention"]

log = logging.getLogger(__name__)
def _trend(ax: Any, x: np.ndarray, y: np.ndarray, color: str, lw: float, ls: str = "-") -> None:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() >= 2 and np.ptp(x[ok]) > 0:
        a, b = np.polyfit(x[ok], y[ok], 1)
        xs = np.linspace(x[ok].min(), x[ok].max(), 2)
        ax.plot(xs, a * xs + b, color=color, lw=lw, ls=ls, zorder=1)


def plot_correlations(
    correlations_csv: str | os.PathLike | None,
    metric_csvs: Sequence[str | os.PathLike],
    success_table_csv: str | os.PathLike,
    out_pdf: str | os.PathLike,
    metric_domain: str = "demo",
    method: str = "pearson",
    success_domain: str = "ood",
    annotate: bool = True,
) -> None:
    """The paper's Fig. 6: attention mass (left) and entropy (right) against OOD success across PVRs.

    Raw PVR red, PVR+AFA blue (a thin line joins a PVR's two points), overall trend grey; rho of each group
    in the legend (from ``correlations_csv``, the table of :func:`correlations`, when given; else computed
    here). Random-init controls are drawn
    hollow and left out of the correlations. With fewer than 3 PVRs the figure says that no correlation is
    defined.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    pts = correlation_points(metric_csvs, success_table_csv, metric_domain, success_domain)
    corr = None
    if correlations_csv is not None and Path(correlations_csv).is_file():
        corr = pd.read_csv(correlations_csv)
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8), constrained_layout=True)
    for ax, metric, xlabel in zip(axes, ("mass", "entropy"),
                                  ("attention mass in robot + object mask", "normalised attention entropy")):
        real = pts[~pts["random_init"]]
        for _, g in real.groupby("pvr"):  # join raw and AFA of the same PVR
            if len(g) == 2 and np.isfinite(g[metric].astype(float)).all():
                ax.plot(g[metric], g["success"], color="0.8", lw=0.6, zorder=0)
        for group in ("pvr", "afa", "pooled"):
            g_all = pts[pts["pooling"].isin(GROUPS[group])]
            g = g_all[~g_all["random_init"]]
            x, y = g[metric].to_numpy(float), g["success"].to_numpy(float)
            n = int((np.isfinite(x) & np.isfinite(y)).sum())
            rho = math.nan
            if corr is not None:
                sel = corr[(corr.group == group) & (corr.metric == metric) & (corr.metric_domain == metric_domain)
                           & (corr.method == method)]  # fmt: skip
                rho = float(sel["rho"].iloc[0]) if len(sel) else math.nan
            elif n >= 3 and np.ptp(x[np.isfinite(x)]) > 0 and np.ptp(y) > 0:
                from afa.stats import correlation

                ok = np.isfinite(x) & np.isfinite(y)
                rho = correlation(x[ok], y[ok], method, reps=200, seed=0)["rho"]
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
    cnn = pts[(pts["pooling"] == "pvr") & ~np.isfinite(pts["mass"].astype(float))]
    note = f" (raw PVR without attention, not drawn: {', '.join(cnn['label'].astype(str))})" if len(cnn) else ""
    fig.suptitle(f"Attention on '{metric_domain}' frames vs {success_domain.upper()} success{note}", fontsize=9)
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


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


def _policy_index(policy_paths: Sequence[str | os.PathLike]) -> dict[tuple[str, str], str]:
    """(pvr, task) -> path of the first ``afa`` policy for it (read from the checkpoints' configs)."""
    import torch

    index: dict[tuple[str, str], str] = {}
    for p in policy_paths:
        if not Path(p).is_file():
            continue
        cfg = torch.load(p, map_location="cpu", weights_only=True).get("config", {})
        if cfg.get("pooling") == "afa":
            index.setdefault((str(cfg.get("pvr")), str(cfg.get("task"))), str(p))
    return index


def plot_attention(
    frames_paths: str | os.PathLike | Sequence[str | os.PathLike],
    policy_paths: str | os.PathLike | Sequence[str | os.PathLike] | None,
    pvr_names: Any,
    out_pdf: str | os.PathLike,
    weights_dir: str | os.PathLike = "resources/weights",
    task: str | None = None,
    domains: Sequence[str] | None = ("id", "lighting", "texture"),
    frames_per_domain: int = 1,
    max_pvrs: int = 6,
    device: str = "cpu",
) -> None:
    """The paper's Figs. 1/7: frames of every domain and the attention heatmaps of PVR vs PVR+AFA.

    One task (``task``, else the first frames file that has an AFA policy of the first PVR). Columns: frames
    (mid-rollout, first rollout of each domain); rows: the frame with the object of interest circled green,
    then per PVR (at most ``max_pvrs``) its own last-layer CLS attention ("no attention" for a CNN) and the
    AFA query's attention (mean over heads) of its ``afa`` policy on that task. Heatmaps are bilinearly
    upsampled (mass preserving) and scaled to their maximum per panel.

    Args:
        frames_paths: one or several ``results/analysis/frames/{task}.h5``.
        policy_paths: ``afa`` policy checkpoints (matched to PVR and task through their configs); may be
            empty, then the AFA rows say so.
        pvr_names: one PVR name (or built PVR) or a list of them.
        out_pdf: the figure.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    as_list = lambda v: [] if v is None else ([v] if isinstance(v, (str, os.PathLike)) else list(v))  # noqa: E731
    frames_paths, policy_paths = as_list(frames_paths), as_list(policy_paths)
    pvrs = [pvr_names] if not isinstance(pvr_names, (list, tuple)) else list(pvr_names)
    if len(pvrs) > max_pvrs:
        log.info("fig_attention: drawing the first %d of %d PVRs", max_pvrs, len(pvrs))
        pvrs = pvrs[:max_pvrs]
    pol = _policy_index(policy_paths)
    names = [p if isinstance(p, str) else getattr(p, "name", "pvr") for p in pvrs]
    by_task = {}
    for p in frames_paths:
        fr = load_frames(p)
        by_task[str(fr["attrs"]["task"])] = fr
    if not by_task:
        raise ValueError("plot_attention: no frames file given")
    if task is None:
        task = next((t for t in by_task if (names[0], t) in pol), next(iter(by_task)))
    if task not in by_task:
        raise ValueError(f"plot_attention: no frames of task {task!r} among {sorted(by_task)}")
    frames = by_task[task]
    idx = _pick_frames(frames, domains, frames_per_domain)
    if not idx:
        raise ValueError(f"frames of {task} have no domain among {domains}")
    images, proprio = frames["images"][idx], frames["proprio"][idx]
    H, W = images.shape[1:3]

    rows: list[tuple[str, np.ndarray | None, tuple[int, int] | None, str]] = []
    for name, spec in zip(names, pvrs):
        pvr = _load_pvr(spec, weights_dir, device)
        label = str(getattr(pvr, "label", name))
        if getattr(pvr, "random_init", False) and "random" not in label:
            label += " (random init)"
        attn, _ = frame_attention(pvr, "pvr", None, images, proprio)
        rows.append((label, attn, tuple(pvr.grid), NO_ATTENTION_NOTE))
        afa_attn, why = None, f"no AFA policy of {name} on {task}"
        if (name, task) in pol:
            from afa.policy import load_policy

            policy, _ = load_policy(pol[(name, task)], map_location=device)
            afa_attn, _ = frame_attention(pvr, "afa", policy, images, proprio)
        rows.append((f"{label} + AFA", afa_attn, tuple(pvr.grid), why))

    n = len(idx)
    fig, axes = plt.subplots(1 + len(rows), n, figsize=(1.7 * n + 0.4, 1.7 * (1 + len(rows)) + 0.3),
                             squeeze=False, constrained_layout=True)  # fmt: skip
    for j, i in enumerate(idx):
        x, y = frames["object_px"][i]
        for r in range(1 + len(rows)):
            ax = axes[r, j]
            ax.set_xticks([]), ax.set_yticks([])
            if r == 0:
                ax.imshow(images[j])
                ax.set_title(f"{frames['domain'][i]} (rollout {frames['rollout'][i]}, step {frames['step'][i]})",
                             fontsize=6.5)  # fmt: skip
                if j == 0:
                    ax.set_ylabel("frame", fontsize=7)
            else:
                label, attn, grid, why = rows[r - 1]
                if attn is None:
                    ax.imshow(images[j], alpha=0.35)
                    ax.text(0.5, 0.5, why.replace(" (", "\n(").replace(" on ", "\non "), transform=ax.transAxes,
                            ha="center", va="center", fontsize=5.5, clip_on=True)  # fmt: skip
                else:
                    heat = upsample_attention(attn[j].mean(0), grid, (H, W), mode="bilinear")
                    ax.imshow(images[j].mean(-1), cmap="gray")
                    ax.imshow(heat / max(heat.max(), 1e-12), cmap="jet", alpha=0.55, vmin=0, vmax=1)
                if j == 0:
                    ax.set_ylabel(label.replace(" (random init)", "\n(random init)"), fontsize=6)
            if np.isfinite(x) and np.isfinite(y):
                ax.add_patch(Circle((x, y), radius=0.09 * W, fill=False, ec="lime", lw=1.3))
    fig.suptitle(f"{task}: PVR attention (CLS, last layer) vs PVR + AFA (query, mean over heads)\n"
                 "object of interest circled green", fontsize=7)  # fmt: skip
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp, dpi=200)
    plt.close(fig)
