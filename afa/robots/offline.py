"""Stage ``real_offline``: how well policies trained on a real dataset predict its held-out recorded actions.

Without the robot, the measurable thing is the action error on episodes the policy never saw: the
held-out in-domain split (``test``) and the out-of-domain one (``ood``). It is not a success rate: a
policy that predicts the recorded action at every step can still fail on the robot (errors compound once
its own actions move the arm off the recorded states), and one that departs from the recording can still
succeed (there are many ways to pick up a cube). It ranks representations on the same frames, nothing more.

Per (PVR, pooling, dataset, split, seed), on every frame of the split, with the policy's mean action
(deterministic) computed from the cached features of those frames (``results/features/{pvr}/{name}-{split}.h5``):

- ``mse``: mean over frames and dimensions of the squared error in the policy's normalised action units
  (each dimension's training range mapped onto [-1, 1], so joints in degrees and a gripper in percent
  weigh alike; for a policy without an action norm these are the actions' own units);
- ``mse_raw``: the same in the dataset's units;
- ``within_tol``: fraction of frames whose every dimension is within ``tolerance`` (normalised units:
  0.1 is 5% of a dimension's training range) of the recorded action.

``offline_table`` aggregates over seeds (and datasets): IQM and a 95% stratified-bootstrap interval
(``afa.core.stats``), per (PVR, pooling, split, metric).
"""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from afa.io import atomic_path, require_file

__all__ = ["offline_errors", "write_offline_csv", "offline_table", "plot_offline", "plot_attention_real",
           "SPLIT_LABELS"]

log = logging.getLogger("afa.robots")

SPLIT_LABELS = {"test": "in-domain (held out)", "ood": "out-of-domain"}
_COLUMNS = ("dataset", "split", "pvr", "pooling", "seed", "n_frames", "mse", "mse_raw", "within_tol", "tolerance")


def _load_split(features_path: str | os.PathLike, demos_path: str | os.PathLike, need_tokens: bool):
    from afa.io import demos as demos_file
    from afa.io import features as features_file

    f = features_file.load_features(features_path, tokens=need_tokens, attention=False)
    d = demos_file.read_demos(demos_path, ("proprio", "actions", "episode"))
    if len(f) != len(d["actions"]) or not np.array_equal(f.episode, d["episode"]):
        raise ValueError(f"{features_path} does not hold the frames of {demos_path}; rebuild the features")
    tok = torch.from_numpy(f.tokens) if need_tokens else None
    return torch.from_numpy(f.global_feat), tok, torch.from_numpy(d["proprio"]), torch.from_numpy(d["actions"]), d["attrs"]


@torch.no_grad()
def offline_errors(policy_path: str | os.PathLike, features_path: str | os.PathLike, demos_path: str | os.PathLike,
                   tolerance: float = 0.1, batch_size: int = 256) -> dict[str, Any]:
    """Action error of one policy checkpoint on one held-out split (see the module docstring)."""
    from afa.policy import load_policy

    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0, got {tolerance}")
    policy, cfg = load_policy(policy_path)
    g, tok, prop, act, attrs = _load_split(features_path, demos_path, policy.pooling.uses_tokens)
    if act.shape[1] != policy.action_dim or prop.shape[1] != policy.proprio_dim:
        raise ValueError(f"{policy_path} acts in {policy.action_dim} dimensions from {policy.proprio_dim}, "
                         f"{demos_path} has {act.shape[1]} and {prop.shape[1]}")
    preds = []
    for s in range(0, len(g), batch_size):
        t = None if tok is None else tok[s : s + batch_size]
        preds.append(policy(t, g[s : s + batch_size], prop[s : s + batch_size]))  # normalised mean
    pred = torch.cat(preds).double()  # (N, A) in [-1, 1]
    if policy.has_action_norm:  # in float64: (a - c) / s, with a the offset from the state for relative actions
        c, s = policy.action_center.double(), policy.action_scale.double()
        base = prop.double() if policy.action_relative else torch.zeros_like(act.double())
        err = pred - (act.double() - base - c) / s
        raw = pred * s + c + base - act.double()
    else:
        err = raw = pred - act.double()
    split = attrs.get("split", "")
    return {
        "dataset": str(cfg.get("task")),
        "split": split.decode() if isinstance(split, bytes) else str(split),
        "pvr": str(cfg.get("pvr")),
        "pooling": str(cfg.get("pooling")),
        "seed": int(cfg.get("seed", 0)),
        "n_frames": int(len(g)),
        "mse": float((err**2).mean()),
        "mse_raw": float((raw**2).mean()),
        "within_tol": float((err.abs() <= tolerance).all(dim=1).double().mean()),
        "tolerance": float(tolerance),
    }


def write_offline_csv(policy_paths: Sequence[str | os.PathLike], features_path: str | os.PathLike,
                      demos_path: str | os.PathLike, out_csv: str | os.PathLike, tolerance: float = 0.1) -> list[dict]:
    """``offline_errors`` of every seed's checkpoint on one split, one row each, written atomically."""
    rows = [offline_errors(p, features_path, demos_path, tolerance) for p in policy_paths]
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return rows


def offline_table(csv_paths: Sequence[str | os.PathLike], out_csv: str | os.PathLike, out_md: str | os.PathLike,
                  reps: int = 2000, seed: int = 0) -> Any:
    """IQM over seeds (a (seeds x datasets) matrix per cell) with 95% stratified-bootstrap intervals.

    Returns the table (pandas): pvr, pooling, split, metric, iqm, ci_low, ci_high, n_runs, n_datasets.
    """
    import pandas as pd

    from afa.core.stats import iqm, stratified_bootstrap_ci

    df = pd.concat([pd.read_csv(require_file(p, "the `real_offline` rule")) for p in csv_paths], ignore_index=True)
    rows = []
    for (pvr, pooling, split), grp in df.groupby(["pvr", "pooling", "split"], sort=True):
        for metric in ("mse", "within_tol"):
            mat = grp.pivot_table(index="seed", columns="dataset", values=metric).dropna().to_numpy()
            lo, hi = stratified_bootstrap_ci(mat, iqm, reps=reps, seed=seed)
            rows.append({"pvr": pvr, "pooling": pooling, "split": split, "metric": metric, "iqm": iqm(mat),
                         "ci_low": lo, "ci_high": hi, "n_runs": mat.shape[0], "n_datasets": mat.shape[1]})
    table = pd.DataFrame(rows)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    lines = [
        "Offline action error on held-out real episodes (IQM over seeds, 95% stratified-bootstrap interval). "
        "MSE in normalised action units (lower is better); within tol = fraction of steps with every "
        f"dimension within {float(df['tolerance'].iloc[0]):g} of the recorded action (higher is better). "
        "Not a success rate.",
        "",
        "| PVR | pooling | split | MSE | within tol |",
        "|---|---|---|---|---|",
    ]
    order = {s: k for k, s in enumerate(SPLIT_LABELS)}  # in-domain before out-of-domain
    groups = sorted(table.groupby(["pvr", "pooling", "split"]), key=lambda kv: (*kv[0][:2], order.get(kv[0][2], 9)))
    for (pvr, pooling, split), grp in groups:
        cell = {r.metric: f"{r.iqm:.4g} [{r.ci_low:.4g}, {r.ci_high:.4g}]" for r in grp.itertuples()}
        lines.append(f"| {pvr} | {pooling} | {SPLIT_LABELS.get(split, split)} | {cell['mse']} | {cell['within_tol']} |")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return table


def plot_offline(table_csv: str | os.PathLike, out_pdf: str | os.PathLike) -> None:
    """Bars of the IQM (intervals as error bars) per (PVR, pooling), one panel per metric, splits side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    t = pd.read_csv(require_file(table_csv, "the `real_table` rule"))
    methods = sorted({(r.pvr, r.pooling) for r in t.itertuples()})
    splits = [s for s in ("test", "ood") if s in set(t["split"])] or sorted(set(t["split"]))
    fig, axes = plt.subplots(1, 2, figsize=(3 + 1.2 * len(methods), 3.2), dpi=100)
    for ax, (metric, label) in zip(axes, (("mse", "action MSE (normalised)"), ("within_tol", "steps within tolerance"))):
        width = 0.8 / max(1, len(splits))
        for k, split in enumerate(splits):
            sub = t[(t["metric"] == metric) & (t["split"] == split)].set_index(["pvr", "pooling"])
            x = np.arange(len(methods)) + (k - (len(splits) - 1) / 2) * width
            y = np.array([sub.loc[m, "iqm"] if m in sub.index else np.nan for m in methods])
            lo = np.array([sub.loc[m, "ci_low"] if m in sub.index else np.nan for m in methods])
            hi = np.array([sub.loc[m, "ci_high"] if m in sub.index else np.nan for m in methods])
            ax.bar(x, y, width, yerr=np.vstack([y - lo, hi - y]), capsize=2, label=SPLIT_LABELS.get(split, split))
        ax.set_xticks(np.arange(len(methods)), [f"{p}\n+{q}" for p, q in methods], fontsize=7)
        ax.set_ylabel(label, fontsize=8)
        if metric == "within_tol":
            ax.set_ylim(0, 1)
        else:
            ax.set_ylim(bottom=0)
    axes[0].legend(fontsize=7)
    fig.suptitle("Offline action error on held-out real episodes (IQM over seeds; not a success rate)", fontsize=8)
    fig.tight_layout()
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def _attention_maps(policy: Any, cfg: dict, d: dict, f: Any, idx: np.ndarray) -> np.ndarray | None:
    """(B, L) attention of frames ``idx``: AFA's query (mean over heads), or for any other pooling the PVR's
    own last-block CLS attention from the feature cache (mean over heads; None when the PVR has none: CNNs)."""
    from afa.policy.pooling import get_pooling

    if get_pooling(cfg["pooling"]).attention_source == "query":
        _, attn = policy(torch.from_numpy(f.tokens[idx]), torch.from_numpy(f.global_feat[idx]),
                         torch.from_numpy(d["proprio"][idx]), return_attention=True)
        return attn.float().mean(dim=1).numpy() if attn.dim() == 3 else attn.float().numpy()
    if f.attention is None:
        return None
    return f.attention[idx].astype(np.float32).mean(axis=1)


def _policy_row(path: str | os.PathLike, splits: Sequence[tuple[str, str, str]], frames_per_split: int):
    """(title, panels) of one checkpoint, panels (name, image, map) on the splits of its dataset and PVR."""
    from afa.io import demos as demos_file
    from afa.io import features as features_file
    from afa.policy import load_policy, upsample_attention

    policy, cfg = load_policy(path)
    panels = []
    for label, demos, feats in splits:
        d = demos_file.read_demos(demos, ("images", "proprio"))
        f = features_file.load_features(feats, attention=True)
        if d["attrs"].get("task") != cfg.get("task") or f.pvr != cfg.get("pvr"):
            continue
        n = len(d["images"])
        idx = np.unique(np.linspace(0, n - 1, frames_per_split).round().astype(int))
        a = _attention_maps(policy, cfg, d, f, idx)
        if a is None:
            log.warning("%s: %s has no attention of its own (no CLS attention in %s); not drawn", path,
                        cfg["pvr"], feats)
            return None
        maps = upsample_attention(a, tuple(cfg["grid"]), d["images"].shape[1:3], mode="bilinear")
        panels += [(f"{label} #{int(i)}", im, m) for i, im, m in zip(idx, d["images"][idx], maps)]
    method = "PVR+AFA" if cfg["pooling"] == "afa" else "PVR" if cfg["pooling"] == "global" else cfg["pooling"]
    return (f"{cfg['pvr']} {method}\n{cfg['task']} seed {cfg.get('seed')}", panels) if panels else None


def _draw_attention_rows(rows: list, out_pdf: str | os.PathLike, frames: str = "real frames") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncol = max(len(p) for _, p in rows)
    fig, axes = plt.subplots(2 * len(rows), ncol, figsize=(1.6 * ncol, 3.2 * len(rows)), dpi=100, squeeze=False)
    for r, (title, panels) in enumerate(rows):
        for c in range(ncol):
            for ax in axes[2 * r : 2 * r + 2, c]:
                ax.axis("off")
            if c >= len(panels):
                continue
            name, im, m = panels[c]
            axes[2 * r, c].imshow(im)
            axes[2 * r, c].set_title(name, fontsize=6)
            axes[2 * r + 1, c].imshow(im)
            axes[2 * r + 1, c].imshow(m / max(float(m.max()), 1e-12), cmap="jet", alpha=0.5, vmin=0, vmax=1)
        axes[2 * r, 0].text(-0.1, 0.5, title, fontsize=6, ha="right", va="center", transform=axes[2 * r, 0].transAxes)
    fig.suptitle(f"Fig. 6 (real world): PVR and PVR+AFA attention on {frames} (mean over heads)", fontsize=8)
    fig.tight_layout()
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


@torch.no_grad()
def plot_attention_real(policy_paths: Sequence[str | os.PathLike], splits: Sequence[tuple[str, str, str]],
                        out_pdf: str | os.PathLike, frames_per_split: int = 3, frames: str = "real frames") -> None:
    """PVR and PVR+AFA attention on real frames: ``fig_attention_real.pdf`` (the paper's Fig. 6).

    A row per checkpoint: an AFA policy's query attention, or for a policy on the PVR's own feature
    (``global``, ...) the PVR's last-block CLS attention (ViTs; a PVR without one, a CNN, is skipped).

    Args:
        policy_paths: checkpoints, one row each (PVR / dataset from their configs).
        splits: (label, demos path, features path) of the held-out splits whose frames are shown; a policy
            is drawn on the splits whose demos are of its dataset.
        frames_per_split: evenly spaced frames of each split. frames: what the frames are, for the title.
    """
    rows = [row for row in (_policy_row(p, splits, frames_per_split) for p in policy_paths) if row]
    if not rows:
        raise ValueError("fig_attention_real: no policy with attention (an AFA query or a ViT's CLS attention) "
                         "matches the given splits")
    _draw_attention_rows(rows, out_pdf, frames)
