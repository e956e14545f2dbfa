"""Stage: aggregate the rollout tables into the study's success tables and its Fig. 4.

Success of a run (one policy: PVR, pooling, task, seed) in a domain is the fraction of its rollouts that
succeeded (a rollout that raised in the simulator counts as a failure). Per (PVR, pooling, domain) the
runs form a (seeds x tasks) matrix; the table reports its interquartile mean with a 95% stratified
bootstrap interval (runs resampled within each task, ``afa.stats``), as in the paper and rliable.
Domains: ``id``, ``ood`` (lighting and texture rollouts together), ``lighting``, ``texture``.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa import stats
from afa.io import atomic_path, display_label, parse_bool
from afa.io.rollouts import load_rollouts
from afa.utils import stable_hash

__all__ = [
    "AGG_DOMAINS",
    "pooling_label",
    "TABLE_COLUMNS",
    "PER_TASK_COLUMNS",
    "aggregate",
    "load_rollouts",
    "plot_results",
    "write_pvr_table",
    "pvr_label",
]

log = logging.getLogger(__name__)

#: Aggregated domain -> the rollout domains it pools.
AGG_DOMAINS: dict[str, tuple[str, ...]] = {
    "id": ("id",),
    "ood": ("lighting", "texture"),
    "lighting": ("lighting",),
    "texture": ("texture",),
}
DOMAIN_LABELS = {"id": "ID", "ood": "OOD", "lighting": "Lighting", "texture": "Texture"}
TABLE_COLUMNS = ("pvr", "label", "random_init", "pooling", "domain", "iqm", "ci_low", "ci_high", "n_runs", "n_tasks")
PER_TASK_COLUMNS = (
    "pvr", "label", "random_init", "pooling", "domain", "task", "iqm", "mean", "std", "n_seeds", "n_rollouts",
)  # fmt: skip


def pvr_label(name: str) -> str:
    """The registry's display label of a PVR (e.g. "DINOv2 ViT-B/14"); the name if it is not registered."""
    try:
        from afa.pvr import get_spec

        return str(get_spec(name).label)
    except Exception:  # noqa: BLE001 - a label is cosmetic; never fail a report on it
        return name


# --------------------------------------------------------------------------------------------------
# aggregation
# --------------------------------------------------------------------------------------------------
def pooling_label(name: str) -> str:
    """A pooling's display label, owned by the pooling (the paper's: "PVR", "PVR+AFA")."""
    from afa.pooling import get_pooling

    return get_pooling(name).label


def _pooling_order(values: Sequence[str]) -> list[str]:
    """The poolings present, in the paper's order (each pooling's ``paper_order``)."""
    from afa.pooling import get_pooling

    seen = list(dict.fromkeys(values))
    return sorted(seen, key=lambda p: (get_pooling(p).paper_order, seen.index(p)))


def _run_success(df: Any, domains: tuple[str, ...]) -> Any:
    """Success rate per (pvr, pooling, task, seed) over the rollouts of ``domains`` (pooled)."""
    sub = df[df["domain"].isin(domains)]
    if sub.empty:
        return None
    have = sub.groupby(["pvr", "pooling", "task", "seed"])["domain"].nunique()
    if (have < len(domains)).any():
        bad = have[have < len(domains)].index[0]
        raise ValueError(f"run {bad} lacks some of the domains {list(domains)}")
    g = sub.groupby(["pvr", "pooling", "task", "seed"])
    return g["success"].mean().rename("success").to_frame().join(g["success"].size().rename("n_rollouts"))


def _score_matrix(runs: Any, pvr: str, pooling: str) -> tuple[np.ndarray, list[str], list[int]]:
    """(seeds x tasks) success matrix of one (pvr, pooling); refuses missing runs."""
    sub = runs.loc[(pvr, pooling)]["success"].unstack("task")  # index seed, columns task
    if sub.isna().any().any():
        missing = [(t, s) for s in sub.index for t in sub.columns if np.isnan(sub.loc[s, t])]
        raise ValueError(
            f"{pvr}/{pooling}: runs missing for (task, seed) {missing[:5]}; the stratified bootstrap needs "
            "every seed of every task (rule evaluate makes them)"
        )
    return sub.to_numpy(dtype=float), list(sub.columns), [int(s) for s in sub.index]


def _fmt_pct(v: float) -> str:
    return f"{100 * v:.1f}"


def aggregate(
    rollout_csvs: Sequence[str | os.PathLike],
    out_csv: str | os.PathLike,
    out_md: str | os.PathLike,
    out_per_task_csv: str | os.PathLike,
    out_per_task_md: str | os.PathLike,
    bootstrap_reps: int = 2000,
    seed: int = 0,
) -> Any:
    """Write the success tables (CSV + Markdown, overall and per task) from rollout tables.

    Args:
        rollout_csvs: ``results/eval/{pvr}/{pooling}/{task}/seed{seed}/rollouts.csv`` files.
        out_csv: ``reports/table_success.csv`` (columns ``TABLE_COLUMNS``; success as a fraction).
        out_md: Markdown version (percent, IQM [95% CI]).
        out_per_task_csv: per-task table (columns ``PER_TASK_COLUMNS``): IQM and mean over seeds.
        out_per_task_md: Markdown version, one table per domain.
        bootstrap_reps: bootstrap replicates per interval.
        seed: seed of the bootstrap (each row derives its own from it and its key: reproducible).

    Returns:
        The overall table as a pandas DataFrame.
    """
    import pandas as pd

    df = load_rollouts(rollout_csvs)
    pvrs = list(dict.fromkeys(df["pvr"]))
    poolings = _pooling_order(df["pooling"])
    random_init = df.groupby("pvr")["random_init"].first().to_dict()
    labels = {p: pvr_label(p) for p in pvrs}

    rows, task_rows = [], []
    for domain, parts in AGG_DOMAINS.items():
        if not set(parts) <= set(df["domain"]):
            log.info("domain %s skipped: the rollouts lack %s", domain, sorted(set(parts) - set(df["domain"])))
            continue
        runs = _run_success(df, parts)
        for pvr in pvrs:
            for pooling in poolings:
                if (pvr, pooling) not in runs.index.droplevel(["task", "seed"]):
                    continue
                m, tasks, seeds = _score_matrix(runs, pvr, pooling)
                lo, hi = stats.stratified_bootstrap_ci(
                    m, stat=stats.iqm, reps=bootstrap_reps, seed=stable_hash("report", seed, pvr, pooling, domain)
                )
                rows.append(
                    dict(pvr=pvr, label=labels[pvr], random_init=bool(random_init[pvr]), pooling=pooling,
                         domain=domain, iqm=stats.iqm(m), ci_low=lo, ci_high=hi, n_runs=m.shape[0],
                         n_tasks=m.shape[1])
                )  # fmt: skip
                n_roll = runs.loc[(pvr, pooling)]["n_rollouts"]
                for j, task in enumerate(tasks):
                    col = m[:, j]
                    task_rows.append(
                        dict(pvr=pvr, label=labels[pvr], random_init=bool(random_init[pvr]), pooling=pooling,
                             domain=domain, task=task, iqm=stats.iqm(col), mean=float(col.mean()),
                             std=float(col.std(ddof=1)) if col.size > 1 else 0.0, n_seeds=col.size,
                             n_rollouts=int(n_roll.xs(task, level="task").sum()))
                    )  # fmt: skip
    if not rows:
        raise ValueError("no (pvr, pooling, domain) could be aggregated from the rollout tables")
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    per_task = pd.DataFrame(task_rows, columns=list(PER_TASK_COLUMNS))

    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_per_task_csv) as tmp:
        per_task.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text(_table_markdown(table, bootstrap_reps))
    with atomic_path(out_per_task_md) as tmp:
        Path(tmp).write_text(_per_task_markdown(per_task))
    return table


def _md_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"


def _table_markdown(table: Any, reps: int) -> str:
    domains = [d for d in AGG_DOMAINS if d in set(table["domain"])]
    n_runs = sorted(set(table["n_runs"]))
    n_tasks = sorted(set(table["n_tasks"]))
    body = []
    for (_pvr, pooling), g in table.groupby(["pvr", "pooling"], sort=False):
        g = g.set_index("domain")
        first = g.iloc[0]
        cells = [
            f"{_fmt_pct(g.loc[d, 'iqm'])} [{_fmt_pct(g.loc[d, 'ci_low'])}, {_fmt_pct(g.loc[d, 'ci_high'])}]"
            if d in g.index else "-"
            for d in domains
        ]  # fmt: skip
        body.append([display_label(first["label"], bool(first["random_init"])), pooling_label(pooling),
                     *cells])  # fmt: skip
    head = (
        "# Success rate (%): IQM over seeds x tasks [95% stratified-bootstrap CI]\n\n"
        f"Runs (seeds) per task: {', '.join(map(str, n_runs))}; tasks: {', '.join(map(str, n_tasks))}; "
        f"{reps} bootstrap replicates. OOD pools the lighting and texture rollouts.\n\n"
    )
    return head + _md_table(["PVR", "Policy", *[DOMAIN_LABELS[d] for d in domains]], body)


def _per_task_markdown(per_task: Any) -> str:
    out = ["# Success rate (%) per task: mean over seeds (IQM over seeds in the CSV)\n"]
    for domain in [d for d in AGG_DOMAINS if d in set(per_task["domain"])]:
        sub = per_task[per_task["domain"] == domain]
        tasks = list(dict.fromkeys(sub["task"]))
        body = []
        for (_pvr, pooling), g in sub.groupby(["pvr", "pooling"], sort=False):
            g = g.set_index("task")
            first = g.iloc[0]
            body.append(
                [display_label(first["label"], bool(first["random_init"])), pooling_label(pooling)]
                + [f"{_fmt_pct(g.loc[t, 'mean'])}" if t in g.index else "-" for t in tasks]
            )
        out.append(f"\n## {DOMAIN_LABELS[domain]}\n\n" + _md_table(["PVR", "Policy", *tasks], body))
    return "".join(out)


# --------------------------------------------------------------------------------------------------
# Fig. 4
# --------------------------------------------------------------------------------------------------
#: Okabe-Ito colours (colour-blind safe): in-domain dark blue, out-of-domain orange.
_DOMAIN_COLOURS = {"id": "#0072B2", "ood": "#E69F00", "lighting": "#CC79A7", "texture": "#009E73"}


def plot_results(table_csv: str | os.PathLike, out_pdf: str | os.PathLike, domains: Sequence[str] = ("id", "ood"),
                 ncols: int | None = None) -> None:  # fmt: skip
    """The paper's Fig. 4: per PVR, ID and OOD success (IQM, 95% CI) of its four policies.

    One panel per PVR (in the table's order), grouped bars per policy (PVR, PVR+TL, PVR+SS, PVR+AFA), one
    bar per domain with its interval as a whisker and the IQM printed above it. Random-init controls
    carry "(random init)" in their panel title and hatched bars. Written as a vector PDF.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd
    from matplotlib.patches import Patch

    table = pd.read_csv(table_csv)
    missing = [c for c in TABLE_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"{table_csv}: missing columns {missing}; it is made by rule report (afa.report.aggregate)")
    table["random_init"] = table["random_init"].map(parse_bool).astype(bool)
    domains = [d for d in domains if d in set(table["domain"])]
    if not domains:
        raise ValueError(f"{table_csv} has none of the domains to plot")
    pvrs = list(dict.fromkeys(table["pvr"]))
    poolings = _pooling_order(table["pooling"])

    n = len(pvrs)
    ncols = ncols or min(n, 4)
    nrows = -(-n // ncols)
    panel_w = 0.75 + 0.62 * len(poolings) * len(domains) / 2
    with plt.rc_context({"font.size": 8, "axes.titlesize": 9, "pdf.fonttype": 42, "ps.fonttype": 42,
                         "axes.spines.top": False, "axes.spines.right": False, "hatch.linewidth": 0.6}):  # fmt: skip
        fig, axes = plt.subplots(nrows, ncols, figsize=(panel_w * ncols, 2.35 * nrows + 0.55), sharey=True,
                                 squeeze=False)  # fmt: skip
        width = 0.8 / len(domains)
        x = np.arange(len(poolings))
        for k, pvr in enumerate(pvrs):
            ax = axes[k // ncols, k % ncols]
            sub = table[table["pvr"] == pvr]
            rand = bool(sub["random_init"].iloc[0])
            for j, domain in enumerate(domains):
                d = sub[sub["domain"] == domain].set_index("pooling").reindex(poolings)
                y = 100 * d["iqm"].to_numpy(dtype=float)
                lo = 100 * d["ci_low"].to_numpy(dtype=float)
                hi = 100 * d["ci_high"].to_numpy(dtype=float)
                xs = x + (j - (len(domains) - 1) / 2) * width
                ax.bar(xs, y, width * 0.92, color=_DOMAIN_COLOURS.get(domain, f"C{j}"),
                       edgecolor="white" if rand else "none", hatch="////" if rand else None, linewidth=0)  # fmt: skip
                ax.errorbar(xs, y, yerr=[y - lo, hi - y], fmt="none", ecolor="black", elinewidth=0.8, capsize=1.8)
                for xi, yi, hi_i in zip(xs, y, hi):
                    if np.isfinite(yi):
                        ax.text(xi, min(hi_i, 100) + 1.5, f"{yi:.0f}", ha="center", va="bottom", fontsize=6)
            title = display_label(str(sub["label"].iloc[0]), rand)
            ax.set_title(title, color="0.35" if rand else "black", fontstyle="italic" if rand else "normal")
            ax.set_xticks(x, [pooling_label(p) for p in poolings], rotation=0)
            ax.tick_params(axis="x", length=0, labelsize=7)
            ax.set_ylim(0, 109)
            ax.set_yticks([0, 25, 50, 75, 100])
            ax.grid(axis="y", color="0.9", linewidth=0.6)
            ax.set_axisbelow(True)
            if k % ncols == 0:
                ax.set_ylabel("Success rate (%)")
        for k in range(n, nrows * ncols):
            axes[k // ncols, k % ncols].set_axis_off()
        handles = [Patch(color=_DOMAIN_COLOURS.get(d, f"C{j}"), label=DOMAIN_LABELS.get(d, d)) for j, d in enumerate(domains)]
        if table["random_init"].any():
            handles.append(Patch(facecolor="0.6", edgecolor="white", hatch="////", label="random-init control"))
        n_runs = int(table["n_runs"].max())
        n_tasks = int(table["n_tasks"].max())
        fig.legend(handles=handles, loc="upper center", ncol=len(handles), frameon=False, bbox_to_anchor=(0.5, 1.0))
        fig.text(0.5, 0.005,
                 f"IQM over {n_runs} seeds x {n_tasks} task{'s' if n_tasks != 1 else ''}; whiskers: 95% "
                 "stratified-bootstrap CI. OOD: randomised lighting and table textures.",
                 ha="center", va="bottom", fontsize=6.5, color="0.3")  # fmt: skip
        fig.tight_layout(rect=(0, 0.04, 1, 0.93))
        with atomic_path(out_pdf) as tmp:
            fig.savefig(tmp)
        plt.close(fig)


# --------------------------------------------------------------------------------------------------
# Table I
# --------------------------------------------------------------------------------------------------
def write_pvr_table(out_md: str | os.PathLike, weights_dir: str | os.PathLike | None = None) -> None:
    """``reports/table_pvrs.md``: the paper's Table I generated from the PVR registry (``afa.pvr``).

    Args:
        out_md: destination.
        weights_dir: if given, a column says whether each PVR's weight file is present there.
    """
    from afa.pvr import zoo_table_markdown

    text = (
        "# PVRs (the paper's Table I), from the registry in afa/pvr\n\n"
        "Random-init rows are controls (random weights), not pre-trained representations.\n\n"
        + zoo_table_markdown(weights_dir)
    )
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text(text)
