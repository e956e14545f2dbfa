"""Stage: aggregate the rollout tables into the study's success tables and its Fig. 4.

Success of a run (one policy: PVR, pooling, task, seed) in a domain is the fraction of its rollouts that
succeeded (a rollout that raised in the simulator counts as a failure). Per (PVR, pooling, domain) the
runs form a (seeds x tasks) matrix; the table reports its interquartile mean with a 95% stratified
bootstrap interval (runs resampled within each task, ``afa.core.stats``), as in the paper and rliable.
Domains: ``id``, ``ood`` (the paper's OOD: lighting and texture rollouts together), each evaluated family
(``lighting``, ``texture``, ``distractors``, ``camera``, ``combined``) and ``all_ood`` (every non-``id``
family evaluated, pooled; written only when it differs from ``ood``).

The claim the paper makes is a difference: AFA minus the raw PVR (pooling ``afa`` minus pooling ``global``,
same PVR). Both policies of a (task, seed) meet the same scenes at the same rollout index, so the difference
is paired per run: ``D[seed, task] = success_afa - success_global``. The paired table reports the **mean** of
``D`` (not its IQM: the IQM of the differences is not the difference of IQMs, and the mean of paired
differences is exactly the difference of the two policies' mean success, so the number reads as "points
gained"), with a 95% stratified bootstrap over seeds within tasks (the same seeds drawn for both policies),
and the OOD gain ratio ``mean_afa / mean_global`` (the paper's "up to 3x") with its interval from the same
draws. The averages table gives the paper's averages over PVRs (mean over the pre-trained, non-random-init
PVRs of each PVR's mean success, per pooling and domain), with intervals from the same bootstrap run per PVR.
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

__all__ = [
    "AGG_DOMAINS",
    "ALL_OOD",
    "PAIRED_COLUMNS",
    "AVERAGE_COLUMNS",
    "agg_domains",
    "pooling_label",
    "pooling_order",
    "TABLE_COLUMNS",
    "PER_TASK_COLUMNS",
    "aggregate",
    "load_rollouts",
    "write_pvr_table",
    "pvr_label",
]

log = logging.getLogger(__name__)

#: Aggregated domain -> the rollout domains it pools ("ood" is the paper's definition).
AGG_DOMAINS: dict[str, tuple[str, ...]] = {
    "id": ("id",),
    "ood": ("lighting", "texture"),
    "lighting": ("lighting",),
    "texture": ("texture",),
    "distractors": ("distractors",),
    "camera": ("camera",),
    "combined": ("combined",),
}
#: The aggregated domain that pools every evaluated non-``id`` family (see :func:`agg_domains`).
ALL_OOD = "all_ood"
DOMAIN_LABELS = {"id": "ID", "ood": "OOD", "lighting": "Lighting", "texture": "Texture", "distractors": "Distractors",
                 "camera": "Camera", "combined": "Combined", ALL_OOD: "All OOD"}  # fmt: skip
#: The paired comparison: the pooling whose gain is measured, and its baseline (the raw PVR).
TREATMENT, BASELINE = "afa", "global"
PAIRED_COLUMNS = (
    "pvr", "label", "random_init", "domain", "afa", "raw", "diff", "ci_low", "ci_high", "ratio", "ratio_low",
    "ratio_high", "n_pvrs", "n_runs", "n_tasks",
)  # fmt: skip
AVERAGE_COLUMNS = ("pooling", "label", "domain", "n_pvrs", "pvrs", "mean", "ci_low", "ci_high", "n_runs", "n_tasks")
#: The ``pvr`` value of the paired rows that average over the pre-trained PVRs.
MEAN_PVRS = "mean_pretrained"
INTERVALS_NOTE = (
    "Intervals: 95% percentile stratified bootstrap, seeds resampled with replacement within each task "
    "(and within each PVR for averages over PVRs). They cover the run-to-run variation at these tasks, PVRs "
    "and rollout counts: training seed, and the scenes and action noise drawn with it. They do not cover "
    "the choice of tasks or of PVRs, nor the finite number of rollouts per run beyond what the seeds show."
)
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
    from afa.policy.pooling import get_pooling

    return get_pooling(name).label


def pooling_order(values: Sequence[str]) -> list[str]:
    """The poolings present, in the paper's order (each pooling's ``paper_order``)."""
    from afa.policy.pooling import get_pooling

    seen = list(dict.fromkeys(values))
    return sorted(seen, key=lambda p: (get_pooling(p).paper_order, seen.index(p)))


def agg_domains(present: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """The aggregated domains computable from the rollout domains ``present``, in table order.

    ``all_ood`` pools every present domain other than ``id``; it is left out when that is just ``ood``.
    """
    have = set(present)
    out = {d: parts for d, parts in AGG_DOMAINS.items() if set(parts) <= have}
    ood_all = tuple(d for d in dict.fromkeys(present) if d != "id")
    if ood_all and set(ood_all) != set(AGG_DOMAINS["ood"]):
        out[ALL_OOD] = tuple(sorted(ood_all))
    return out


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
    out_paired_csv: str | os.PathLike | None = None,
    out_averages_csv: str | os.PathLike | None = None,
) -> Any:
    """Write the success tables (CSV + Markdown, overall and per task) from rollout tables.

    The Markdown table also holds the paired difference AFA minus raw PVR and the averages over PVRs the
    paper quotes; ``out_paired_csv`` (columns ``PAIRED_COLUMNS``) and ``out_averages_csv`` (columns
    ``AVERAGE_COLUMNS``) write them as CSV.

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
    poolings = pooling_order(df["pooling"])
    random_init = df.groupby("pvr")["random_init"].first().to_dict()
    labels = {p: pvr_label(p) for p in pvrs}

    domains = agg_domains(list(dict.fromkeys(df["domain"])))
    skipped = [d for d in AGG_DOMAINS if d not in domains]
    if skipped:
        log.info("domains %s skipped: the rollouts lack them", skipped)
    rows, task_rows, paired_rows, avg_rows = [], [], [], []
    real = [p for p in pvrs if not random_init[p]]
    for domain, parts in domains.items():
        runs = _run_success(df, parts)
        mats: dict[tuple[str, str], np.ndarray] = {}
        for pvr in pvrs:
            for pooling in poolings:
                if (pvr, pooling) not in runs.index.droplevel(["task", "seed"]):
                    continue
                m, tasks, seeds = _score_matrix(runs, pvr, pooling)
                mats[(pvr, pooling)] = m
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
        paired_rows += _paired_rows(mats, pvrs, real, labels, random_init, domain, bootstrap_reps, seed)
        avg_rows += _average_rows(mats, poolings, real, domain, bootstrap_reps, seed)
    if not rows:
        raise ValueError("no (pvr, pooling, domain) could be aggregated from the rollout tables")
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    per_task = pd.DataFrame(task_rows, columns=list(PER_TASK_COLUMNS))
    paired = pd.DataFrame(paired_rows, columns=list(PAIRED_COLUMNS))
    averages = pd.DataFrame(avg_rows, columns=list(AVERAGE_COLUMNS))

    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_per_task_csv) as tmp:
        per_task.to_csv(tmp, index=False, float_format="%.6g")
    for path, t in ((out_paired_csv, paired), (out_averages_csv, averages)):
        if path is not None:
            with atomic_path(path) as tmp:
                t.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text(_table_markdown(table, bootstrap_reps, domains) + _paired_markdown(paired)
                             + _averages_markdown(averages))  # fmt: skip
    with atomic_path(out_per_task_md) as tmp:
        Path(tmp).write_text(_per_task_markdown(per_task))
    return table


def _paired_rows(mats: dict[tuple[str, str], np.ndarray], pvrs: Sequence[str], real: Sequence[str],
                 labels: dict[str, str], random_init: dict[str, Any], domain: str, reps: int,
                 seed: int) -> list[dict[str, Any]]:  # fmt: skip
    """Paired AFA - raw rows of one domain: one per PVR with both poolings, then their mean over real PVRs."""
    both = [p for p in pvrs if (p, TREATMENT) in mats and (p, BASELINE) in mats]
    groups = [(p, [p]) for p in both]
    if len([p for p in both if p in real]) > 1:
        groups.append((MEAN_PVRS, [p for p in both if p in real]))
    out = []
    for name, members in groups:
        r = stats.paired_bootstrap([mats[(p, TREATMENT)] for p in members], [mats[(p, BASELINE)] for p in members],
                             reps=reps, seed=stable_hash("paired", seed, name, domain))  # fmt: skip
        m0 = mats[(members[0], TREATMENT)]
        out.append(dict(pvr=name, label=labels[name] if name in labels else "Mean over pre-trained PVRs",
                        random_init=bool(random_init[name]) if name in random_init else False, domain=domain,
                        afa=r["treated"], raw=r["baseline"], diff=r["diff"], ci_low=r["ci_low"],
                        ci_high=r["ci_high"], ratio=r["ratio"], ratio_low=r["ratio_low"], ratio_high=r["ratio_high"],
                        n_pvrs=len(members), n_runs=m0.shape[0], n_tasks=m0.shape[1]))  # fmt: skip
    return out


def _average_rows(mats: dict[tuple[str, str], np.ndarray], poolings: Sequence[str], real: Sequence[str],
                  domain: str, reps: int, seed: int) -> list[dict[str, Any]]:  # fmt: skip
    """The paper's averages over PVRs: per pooling, the mean over real PVRs of each PVR's mean success."""
    out = []
    for pooling in poolings:
        members = [p for p in real if (p, pooling) in mats]
        if not members:
            continue
        ms = [mats[(p, pooling)] for p in members]
        r = stats.paired_bootstrap(ms, ms, reps=reps, seed=stable_hash("average", seed, pooling, domain))
        out.append(dict(pooling=pooling, label=pooling_label(pooling), domain=domain, n_pvrs=len(members),
                        pvrs=" ".join(members), mean=r["treated"], ci_low=r["treated_low"], ci_high=r["treated_high"],
                        n_runs=ms[0].shape[0], n_tasks=ms[0].shape[1]))  # fmt: skip
    return out


def _ci(v: float, lo: float, hi: float, pct: bool = True) -> str:
    f = _fmt_pct if pct else (lambda x: "-" if not np.isfinite(x) else f"{x:.2f}")
    return f"{f(v)} [{f(lo)}, {f(hi)}]" if np.isfinite(v) else "-"


def _paired_markdown(paired: Any) -> str:
    if paired.empty:
        return (f"\n## AFA minus raw PVR\n\nNo PVR has both the `{TREATMENT}` and the `{BASELINE}` pooling: no "
                "paired difference.\n")  # fmt: skip
    domains = list(dict.fromkeys(paired["domain"]))
    body, ratio_body = [], []
    for _pvr, g in paired.groupby("pvr", sort=False):
        g = g.set_index("domain")
        first = g.iloc[0]
        name = display_label(first["label"], bool(first["random_init"]))
        body.append([name, *[_ci(g.loc[d, "diff"], g.loc[d, "ci_low"], g.loc[d, "ci_high"]) if d in g.index else "-"
                             for d in domains]])  # fmt: skip
        ratio_body.append([name, *[_ci(g.loc[d, "ratio"], g.loc[d, "ratio_low"], g.loc[d, "ratio_high"], pct=False)
                                   if d in g.index else "-" for d in domains]])  # fmt: skip
    head = [DOMAIN_LABELS.get(d, d) for d in domains]
    return (
        "\n## AFA minus raw PVR (points): mean of the paired differences over seeds x tasks [95% CI]\n\n"
        "Paired per run: PVR+AFA and PVR of the same PVR, task and seed met the same scenes at the same rollout "
        "index. Mean, not IQM: the mean of paired differences equals the difference of mean success. "
        "Intervals resample the seeds within each task, the same draw for both policies.\n\n"
        + _md_table(["PVR", *head], body)
        + "\n## Gain ratio PVR+AFA / PVR (mean success; the paper's \"up to 3x\" is OOD) [95% CI]\n\n"
        + _md_table(["PVR", *head], ratio_body)
    )


def _averages_markdown(averages: Any) -> str:
    if averages.empty:
        return "\n## Averages over PVRs\n\nNo pre-trained (non-random-init) PVR: no average.\n"
    domains = list(dict.fromkeys(averages["domain"]))
    body = []
    for pooling, g in averages.groupby("pooling", sort=False):
        g = g.set_index("domain")
        body.append([pooling_label(pooling), str(int(g["n_pvrs"].max())),
                     *[_ci(g.loc[d, "mean"], g.loc[d, "ci_low"], g.loc[d, "ci_high"]) if d in g.index else "-"
                       for d in domains]])  # fmt: skip
    pvrs = " ".join(dict.fromkeys(" ".join(averages["pvrs"]).split()))
    return (
        "\n## Averages the paper quotes: mean success (%) over the pre-trained PVRs [95% CI]\n\n"
        "Mean over PVRs of each PVR's mean success over seeds x tasks (the paper's in-domain average: 63.1% PVR, "
        f"66.4% PVR+AFA); random-init controls left out. PVRs: {pvrs}.\n\n"
        + _md_table(["Policy", "PVRs", *[DOMAIN_LABELS.get(d, d) for d in domains]], body)
    )


def _md_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"


def _table_markdown(table: Any, reps: int, agg: dict[str, tuple[str, ...]]) -> str:
    domains = [d for d in agg if d in set(table["domain"])]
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
        f"{reps} bootstrap replicates. OOD pools the lighting and texture rollouts (the paper's definition)"
        + (f"; All OOD pools {', '.join(agg[ALL_OOD])}" if ALL_OOD in agg else "")
        + f".\n\n{INTERVALS_NOTE}\n\n"
    )
    return head + _md_table(["PVR", "Policy", *[DOMAIN_LABELS[d] for d in domains]], body)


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
                + [f"{_fmt_pct(g.loc[t, 'mean'])}" if t in g.index else "-" for t in tasks]
            )
        out.append(f"\n## {DOMAIN_LABELS[domain]} (mean over seeds)\n\n" + _md_table(["PVR", "Policy", *tasks], body))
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
