"""Stage: aggregate the rollout tables into the study's success tables and its Fig. 4.

Success of a run (one policy: PVR, pooling, task, seed) in a domain is the fraction of its rollouts that
succeeded (a rollout that raised in the simulator counts as a failure). Per (PVR, pooling, domain) the
runs form a (seeds x tasks) matrix. The headline of every success table is the paper's statistic: the IQM
success rate per task (the 25%-trimmed mean over its seeds), averaged across tasks
(``afa.core.stats.task_iqm``), with a 95% stratified bootstrap interval (seeds resampled within each task).
Beside it, labelled, rliable's pooled IQM over the seeds x tasks entries and the plain mean. An interval
from <= 4 seeds (``FEW_SEEDS``), or one whose resamples all agree, carries a flag (``afa.core.stats.interval_flag``).
Domains: ``id``, ``ood`` (the paper's OOD: lighting and texture rollouts together), each evaluated family
(``lighting``, ``texture``, ``distractors``, ``camera``, ``combined``) and ``all_ood`` (every non-``id``
family evaluated, pooled; written only when it differs from ``ood``).

Paired differences between poolings, the gain ratio and the averages over PVRs are in
:mod:`afa.report.comparisons`; the capacity table in :mod:`afa.report.capacity`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa.core import stats
from afa.core.utils import stable_hash
from afa.io import atomic_path, display_label
from afa.io.rollouts import load_rollouts
from afa.report.common import (
    AGG_DOMAINS,
    ALL_OOD,
    DOMAIN_LABELS,
    FLAG_NOTE,
    INTERVALS_NOTE,
    agg_domains,
    ci_cell,
    fmt_pct,
    md_table,
    pooling_label,
    pooling_order,
    pvr_label,
)
from afa.report.comparisons import (
    AVERAGE_COLUMNS,
    MEAN_PVRS,
    PAIRED_COLUMNS,
    average_rows,
    averages_markdown,
    paired_markdown,
    paired_rows,
)

__all__ = ["AGG_DOMAINS", "ALL_OOD", "DOMAIN_LABELS", "PAIRED_COLUMNS", "AVERAGE_COLUMNS", "MEAN_PVRS", "agg_domains",
           "pooling_label", "pooling_order", "TABLE_COLUMNS", "PER_TASK_COLUMNS", "aggregate", "load_rollouts",
           "write_pvr_table", "pvr_label"]  # fmt: skip

log = logging.getLogger(__name__)

TABLE_COLUMNS = ("pvr", "label", "random_init", "pooling", "domain", "iqm", "ci_low", "ci_high", "iqm_pooled",
                 "pooled_low", "pooled_high", "mean", "flag", "n_runs", "n_tasks")  # fmt: skip
PER_TASK_COLUMNS = (
    "pvr", "label", "random_init", "pooling", "domain", "task", "iqm", "mean", "std", "n_seeds", "n_rollouts",
)  # fmt: skip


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


def _success_row(m: np.ndarray, key: dict[str, Any], reps: int, seed: int) -> dict[str, Any]:
    """The table row of one (pvr, pooling, domain) matrix: the paper's IQM, the pooled IQM, the mean."""
    s = stable_hash("report", seed, key["pvr"], key["pooling"], key["domain"])
    lo, hi = stats.stratified_bootstrap_ci(m, stat=stats.task_iqm, reps=reps, seed=s)
    p_lo, p_hi = stats.stratified_bootstrap_ci(m, stat=stats.iqm, reps=reps, seed=s)
    return key | dict(iqm=stats.task_iqm(m), ci_low=lo, ci_high=hi, iqm_pooled=stats.iqm(m), pooled_low=p_lo,
                      pooled_high=p_hi, mean=stats.mean_score(m), flag=stats.interval_flag(m.shape[0], lo, hi),
                      n_runs=m.shape[0], n_tasks=m.shape[1])  # fmt: skip


def _task_rows(m: np.ndarray, tasks: list[str], n_roll: Any, key: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for j, task in enumerate(tasks):
        col = m[:, j]
        out.append(key | dict(task=task, iqm=stats.iqm(col), mean=float(col.mean()),
                              std=float(col.std(ddof=1)) if col.size > 1 else 0.0, n_seeds=col.size,
                              n_rollouts=int(n_roll.xs(task, level="task").sum())))  # fmt: skip
    return out


def _domain_tables(df: Any, domains: dict[str, tuple[str, ...]], reps: int, seed: int) -> tuple[list, ...]:
    """Rows of the success, per-task, paired and averages tables, domain by domain."""
    import pandas as pd

    pvrs = list(dict.fromkeys(df["pvr"]))
    poolings = pooling_order(df["pooling"])
    random_init = df.groupby("pvr")["random_init"].first().to_dict()
    labels = {p: pvr_label(p) for p in pvrs}
    real = [p for p in pvrs if not random_init[p]]
    rows, task_rows, paired, avg = [], [], [], []
    for domain, parts in domains.items():
        runs = _run_success(df, parts)
        have = set(runs.index.droplevel(["task", "seed"]))
        mats: dict[tuple[str, str], Any] = {}  # (pvr, pooling) -> success, index seed, columns task: joined by label
        for pvr, pooling in ((p, q) for p in pvrs for q in poolings if (p, q) in have):
            m, tasks, seeds = _score_matrix(runs, pvr, pooling)
            mats[(pvr, pooling)] = pd.DataFrame(m, index=seeds, columns=tasks)
            key = dict(pvr=pvr, label=labels[pvr], random_init=bool(random_init[pvr]), pooling=pooling, domain=domain)
            rows.append(_success_row(m, key, reps, seed))
            task_rows += _task_rows(m, tasks, runs.loc[(pvr, pooling)]["n_rollouts"], key)
        paired += paired_rows(mats, pvrs, real, labels, random_init, domain, reps, seed)
        avg += average_rows(mats, poolings, real, domain, reps, seed)
    return rows, task_rows, paired, avg


def aggregate(
    rollout_csvs: Sequence[str | os.PathLike],
    out_csv: str | os.PathLike,
    out_md: str | os.PathLike,
    out_per_task_csv: str | os.PathLike,
    out_per_task_md: str | os.PathLike,
    bootstrap_reps: int = 2000,
    seed: int = 0,
    out_paired_csv: str | os.PathLike | None = None,
    out_averages_csv: str | os.PathLike | None = None,
) -> Any:
    """Write the success tables (CSV + Markdown, overall and per task) from rollout tables.

    The Markdown table also holds the paired differences between poolings and the averages over PVRs the
    paper quotes (:mod:`afa.report.comparisons`); ``out_paired_csv`` (columns ``PAIRED_COLUMNS``) and
    ``out_averages_csv`` (columns ``AVERAGE_COLUMNS``) write them as CSV.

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
    domains = agg_domains(list(dict.fromkeys(df["domain"])))
    skipped = [d for d in AGG_DOMAINS if d not in domains]
    if skipped:
        log.info("domains %s skipped: the rollouts lack them", skipped)
    rows, task_rows, paired_list, avg_rows = _domain_tables(df, domains, bootstrap_reps, seed)
    if not rows:
        raise ValueError("no (pvr, pooling, domain) could be aggregated from the rollout tables")
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    per_task = pd.DataFrame(task_rows, columns=list(PER_TASK_COLUMNS))
    paired = pd.DataFrame(paired_list, columns=list(PAIRED_COLUMNS))
    averages = pd.DataFrame(avg_rows, columns=list(AVERAGE_COLUMNS))
    for path, t in ((out_csv, table), (out_per_task_csv, per_task), (out_paired_csv, paired),
                    (out_averages_csv, averages)):  # fmt: skip
        if path is not None:
            with atomic_path(path) as tmp:
                t.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text(_table_markdown(table, bootstrap_reps, domains) + paired_markdown(paired)
                             + averages_markdown(averages))  # fmt: skip
    with atomic_path(out_per_task_md) as tmp:
        Path(tmp).write_text(_per_task_markdown(per_task))
    return table


def _success_body(table: Any, domains: Sequence[str], value: str, lo: str, hi: str) -> list[list[str]]:
    body = []
    for (_pvr, pooling), g in table.groupby(["pvr", "pooling"], sort=False):
        g = g.set_index("domain")
        first = g.iloc[0]
        cells = [ci_cell(g.loc[d, value], g.loc[d, lo], g.loc[d, hi], g.loc[d, "n_runs"])
                 if d in g.index else "-" for d in domains]  # fmt: skip
        body.append([display_label(first["label"], bool(first["random_init"])), pooling_label(pooling), *cells])
    return body


def _table_markdown(table: Any, reps: int, agg: dict[str, tuple[str, ...]]) -> str:
    domains = [d for d in agg if d in set(table["domain"])]
    n_runs = sorted(set(table["n_runs"]))
    n_tasks = sorted(set(table["n_tasks"]))
    head = ["PVR", "Policy", *[DOMAIN_LABELS[d] for d in domains]]
    intro = (
        "# Success rate (%): IQM per task, averaged across tasks (the paper's) [95% CI over training seeds, "
        "resampled within each task]\n\n"
        f"Runs (seeds) per task: {', '.join(map(str, n_runs))}; tasks: {', '.join(map(str, n_tasks))}; "
        f"{reps} bootstrap replicates. OOD pools the lighting and texture rollouts (the paper's definition)"
        + (f"; All OOD pools {', '.join(agg[ALL_OOD])}" if ALL_OOD in agg else "")
        + f".\n\n{INTERVALS_NOTE}\n\n{FLAG_NOTE}\n\n"
    )
    pooled = (
        "\n## Beside it: pooled IQM over all seeds x tasks entries (rliable's; not the paper's statistic: it can "
        "trim whole easy or hard tasks) [95% CI, the same draws]\n\n"
        + md_table(head, _success_body(table, domains, "iqm_pooled", "pooled_low", "pooled_high"))
    )
    return intro + md_table(head, _success_body(table, domains, "iqm", "ci_low", "ci_high")) + pooled


def _per_task_markdown(per_task: Any) -> str:
    out = ["# Success rate (%) per task: MEAN over seeds (not IQM; the CSV also has the IQM over seeds)\n"]
    for domain in list(dict.fromkeys(per_task["domain"])):
        sub = per_task[per_task["domain"] == domain]
        tasks = list(dict.fromkeys(sub["task"]))
        body = []
        for (_pvr, pooling), g in sub.groupby(["pvr", "pooling"], sort=False):
            g = g.set_index("task")
            first = g.iloc[0]
            body.append(
                [display_label(first["label"], bool(first["random_init"])), pooling_label(pooling)]
                + [f"{fmt_pct(g.loc[t, 'mean'])}" if t in g.index else "-" for t in tasks]
            )
        out.append(f"\n## {DOMAIN_LABELS[domain]} (mean over seeds)\n\n" + md_table(["PVR", "Policy", *tasks], body))
    return "".join(out)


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
