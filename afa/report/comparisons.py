"""Comparisons between poolings (paired differences, the gain ratio) and the averages over PVRs.

Both policies of a (PVR, task, seed) meet the same layouts and scenes at the same rollout index, so a
difference between two poolings is paired per run: ``D[seed, task] = success_treated - success_baseline``.
The paired tables report the **mean** of ``D`` (the mean of paired differences is exactly the difference of
the two policies' mean success, so it reads as "points gained"; the IQM of differences is no difference of
IQMs), with a 95% stratified bootstrap over seeds within tasks (the same draw for both policies). Pairs:
:data:`COMPARISONS` (AFA against the raw PVR, Spatial Softmax and TokenLearner). The gain ratio is the ratio
of **mean** success, AFA over the raw PVR (the paper's "up to 3x", OOD), from the same draws.

The averages over pre-trained PVRs are, per pooling and domain, the mean over PVRs of each PVR's IQM
(per task, averaged across tasks: the paper's 63.1% -> 66.4% in-domain), with the mean over PVRs of each PVR's
mean success beside it; both from one bootstrap draw.

Runs are paired by their labels, never by position: the sides of a comparison or an average are joined on
(task, seed) (:func:`aligned_blocks`), and sides that do not hold the same runs raise, naming the missing
(PVR, pooling, task, seed). Runs of one seed share layouts, scenes and action noise across PVRs, so an
average over PVRs draws the seeds of each task once and applies that draw to every PVR (and both poolings).
Every interval cell is flagged by the one rule ``afa.core.stats.interval_flag`` (``ci_cell``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from afa.core import stats
from afa.core.utils import stable_hash
from afa.io import display_label
from afa.report.common import DOMAIN_LABELS, FLAG_NOTE, ci_cell, md_table, pooling_label

__all__ = ["COMPARISONS", "PAIRED_COLUMNS", "AVERAGE_COLUMNS", "MEAN_PVRS", "paired_rows", "average_rows",
           "paired_markdown", "averages_markdown", "aligned_blocks"]  # fmt: skip

#: (treated, baseline) pooling pairs with a paired difference; the first is the paper's claim (AFA vs raw PVR).
COMPARISONS: tuple[tuple[str, str], ...] = (("afa", "global"), ("afa", "ss"), ("afa", "tl"))
PAIRED_COLUMNS = (
    "pvr", "label", "random_init", "domain", "treated", "baseline", "stat", "treated_value", "baseline_value", "diff",
    "ci_low", "ci_high", "ratio", "ratio_low", "ratio_high", "flag", "n_pvrs", "pvrs", "n_runs", "n_tasks",
)  # fmt: skip
AVERAGE_COLUMNS = ("pooling", "label", "domain", "n_pvrs", "pvrs", "iqm", "ci_low", "ci_high", "mean", "mean_low",
                   "mean_high", "flag", "n_runs", "n_tasks")  # fmt: skip
#: The ``pvr`` value of the paired rows that average over the pre-trained PVRs.
MEAN_PVRS = "mean_pretrained"


def aligned_blocks(sides: dict[tuple[str, str], Any], what: str) -> tuple[list[np.ndarray], list[str], list[int]]:
    """The (seeds x tasks) matrices of ``sides``, joined on their (task, seed) labels, in one row/column order.

    Args:
        sides: ``(pvr, pooling) -> DataFrame`` (index seed, columns task) of the blocks that one average or one
            paired difference combines.
        what: what they are for, in the error message.

    Returns:
        (matrices, tasks, seeds): every matrix with the same task in the same column and the same seed in the
        same row (sorted by label), so that one draw of seeds applies to all of them.

    Raises:
        ValueError: when the sides do not hold the same runs, naming each missing (PVR, pooling, task, seed).
    """
    keys = {k: {(str(t), int(sd)) for t in f.columns for sd in f.index} for k, f in sides.items()}
    union = set().union(*keys.values())
    missing = [(pvr, pooling, t, sd) for (pvr, pooling), have in keys.items() for t, sd in sorted(union - have)]
    if missing:
        shown = ", ".join(f"({pvr}/{pooling}, {t}, seed {sd})" for pvr, pooling, t, sd in missing[:8])
        more = f" and {len(missing) - 8} more" if len(missing) > 8 else ""
        raise ValueError(f"{what}: the sides do not hold the same runs; missing (PVR/pooling, task, seed): "
                         f"{shown}{more}. Evaluate the missing runs (rule evaluate) or leave that PVR, pooling or "
                         "seed out of the config for all of them")  # fmt: skip
    tasks = sorted({t for t, _ in union})
    seeds = sorted({sd for _, sd in union})
    mats = []
    for f in sides.values():
        g = f.copy()
        g.columns = [str(c) for c in g.columns]
        g.index = [int(i) for i in g.index]
        mats.append(g.loc[seeds, tasks].to_numpy(dtype=float))
    return mats, tasks, seeds


def paired_rows(mats: dict[tuple[str, str], Any], pvrs: Sequence[str], real: Sequence[str],
                labels: dict[str, str], random_init: dict[str, Any], domain: str, reps: int,
                seed: int) -> list[dict[str, Any]]:  # fmt: skip
    """Paired rows of one domain, per comparison: one per PVR with both poolings, then their mean over real PVRs.

    ``mats``: ``(pvr, pooling) -> DataFrame`` (index seed, columns task) of success. The two poolings of a
    PVR are joined on (task, seed); the mean over PVRs joins every PVR's two sides on (task, seed) and draws
    the seeds once for all of them (``afa.core.stats.paired_bootstrap``). Sides that do not hold the same runs
    raise, naming the missing (PVR, pooling, task, seed). A PVR without one of the two poolings at all has no
    row; the ``pvrs`` column says which PVRs a row averages. A LeRobot baseline (rows of ``pvr`` ``lerobot``)
    is paired with each PVR's AFA policy of the same (task, seed): they met the same layouts and scenes too.
    """
    from afa.baselines import BASELINE_PVR

    out = []
    lerobot = {q: m for (p, q), m in mats.items() if p == BASELINE_PVR}
    for treated, baseline in _comparisons(lerobot):
        ref = {p: (BASELINE_PVR, baseline) if baseline in lerobot else (p, baseline) for p in pvrs
               if p != BASELINE_PVR and (baseline in lerobot or (p, baseline) in mats)}  # fmt: skip
        both = [p for p in pvrs if p in ref and (p, treated) in mats]
        groups = [(p, [p]) for p in both]
        if len([p for p in both if p in real]) > 1:
            groups.append((MEAN_PVRS, [p for p in both if p in real]))
        for name, members in groups:
            sides = {}
            for p in members:
                sides[(p, treated)] = mats[(p, treated)]
                sides[ref[p]] = mats[ref[p]]
            what = f"{pooling_label(treated)} - {pooling_label(baseline)} of {', '.join(members)} ({domain})"
            aligned, tasks, seeds = aligned_blocks(sides, what)
            k = {key: i for i, key in enumerate(sides)}
            t_blocks = [aligned[k[(p, treated)]] for p in members]
            b_blocks = [aligned[k[ref[p]]] for p in members]
            key = ("paired", seed, name, domain) if baseline == "global" else ("paired", seed, name, domain, baseline)
            r = stats.paired_bootstrap(t_blocks, b_blocks, reps=reps, seed=stable_hash(*key), stat=stats.mean_score)
            out.append(dict(pvr=name, label=labels.get(name, "Mean over pre-trained PVRs"),
                            random_init=bool(random_init.get(name, False)), domain=domain, treated=treated,
                            baseline=baseline, stat="mean", treated_value=r["treated"], baseline_value=r["baseline"],
                            diff=r["diff"], ci_low=r["ci_low"], ci_high=r["ci_high"], ratio=r["ratio"],
                            ratio_low=r["ratio_low"], ratio_high=r["ratio_high"],
                            flag=stats.interval_flag(len(seeds), r["ci_low"], r["ci_high"]), n_pvrs=len(members),
                            pvrs=" ".join(members), n_runs=len(seeds), n_tasks=len(tasks)))  # fmt: skip
    return out


def _comparisons(baselines: Any) -> list[tuple[str, str]]:
    """:data:`COMPARISONS`, then AFA against each LeRobot baseline present."""
    return [*COMPARISONS, *(("afa", b) for b in baselines)]


def average_rows(mats: dict[tuple[str, str], Any], poolings: Sequence[str], real: Sequence[str],
                 domain: str, reps: int, seed: int) -> list[dict[str, Any]]:  # fmt: skip
    """Per pooling, the mean over real PVRs of each PVR's IQM (the paper's) and of each PVR's mean success.

    The PVRs are joined on (task, seed) and one draw of seeds per task is applied to all of them; PVRs
    that do not hold the same runs raise, naming the missing (PVR, pooling, task, seed).
    """
    out = []
    for pooling in poolings:
        members = [p for p in real if (p, pooling) in mats]
        if not members:
            continue
        ms, tasks, seeds = aligned_blocks({(p, pooling): mats[(p, pooling)] for p in members},
                                          f"the mean over PVRs of {pooling_label(pooling)} ({domain})")  # fmt: skip
        s = stable_hash("average", seed, pooling, domain)
        q = stats.paired_bootstrap(ms, ms, reps=reps, seed=s, stat=stats.task_iqm)
        m = stats.paired_bootstrap(ms, ms, reps=reps, seed=s, stat=stats.mean_score)  # the same draws
        out.append(dict(pooling=pooling, label=pooling_label(pooling), domain=domain, n_pvrs=len(members),
                        pvrs=" ".join(members), iqm=q["treated"], ci_low=q["treated_low"], ci_high=q["treated_high"],
                        mean=m["treated"], mean_low=m["treated_low"], mean_high=m["treated_high"],
                        flag=stats.interval_flag(len(seeds), q["treated_low"], q["treated_high"]),
                        n_runs=len(seeds), n_tasks=len(tasks)))  # fmt: skip
    return out


def _by_pvr(paired: Any, domains: Sequence[str], value: str, lo: str, hi: str, pct: bool) -> list[list[str]]:
    body = []
    for _pvr, g in paired.groupby("pvr", sort=False):
        g = g.set_index("domain")
        first = g.iloc[0]
        name = display_label(first["label"], bool(first["random_init"]))
        if first["pvr"] == MEAN_PVRS and isinstance(first.get("pvrs"), str) and first["pvrs"]:
            name = f"{name} ({', '.join(first['pvrs'].split())})"
        body.append([name, *[ci_cell(g.loc[d, value], g.loc[d, lo], g.loc[d, hi], g.loc[d, "n_runs"], pct)
                             if d in g.index else "-" for d in domains]])  # fmt: skip
    return body


def paired_markdown(paired: Any) -> str:
    """One table per comparison (difference of mean success, points), then the gain ratio of AFA over the raw PVR."""
    if paired.empty:
        return "\n## Paired differences between poolings\n\nNo PVR has two poolings of a comparison: no paired difference.\n"
    domains = list(dict.fromkeys(paired["domain"]))
    head = ["PVR", *[DOMAIN_LABELS.get(d, d) for d in domains]]
    out = []
    present = [b for b in dict.fromkeys(paired["baseline"]) if (("afa", b) not in COMPARISONS)]
    for treated, baseline in _comparisons(present):
        sub = paired[(paired["treated"] == treated) & (paired["baseline"] == baseline)]
        if sub.empty:
            continue
        t, b = pooling_label(treated), pooling_label(baseline)
        out.append(
            f"\n## {t} minus {b} (points): MEAN of the paired differences over seeds x tasks "
            "[95% CI over training seeds, resampled within tasks, the same draw for both and for every PVR]\n\n"
            f"Paired per run: {t} and {b} of the same task and seed (and PVR) met the same layouts and scenes at the "
            "same rollout index. Statistic: the mean (the mean of paired differences equals the difference of "
            "mean success), not the IQM of the success tables.\n\n"
            + md_table(head, _by_pvr(sub, domains, "diff", "ci_low", "ci_high", True))
        )
    gain = paired[(paired["treated"] == "afa") & (paired["baseline"] == "global")]
    if not gain.empty:
        out.append("\n## Gain ratio PVR+AFA / PVR: ratio of MEAN success (the paper's \"up to 3x\" is OOD) "
                   "[95% CI over training seeds]\n\n" + md_table(head, _by_pvr(gain, domains, "ratio", "ratio_low",
                                                                                 "ratio_high", False)))  # fmt: skip
    return "".join(out) + f"\n{FLAG_NOTE}\n"


def averages_markdown(averages: Any) -> str:
    if averages.empty:
        return "\n## Averages over PVRs\n\nNo pre-trained (non-random-init) PVR: no average.\n"
    domains = list(dict.fromkeys(averages["domain"]))
    iqm_body, mean_body = [], []
    for pooling, g in averages.groupby("pooling", sort=False):
        g = g.set_index("domain")
        lead = [pooling_label(pooling), str(int(g["n_pvrs"].max()))]
        iqm_body.append(lead + [ci_cell(g.loc[d, "iqm"], g.loc[d, "ci_low"], g.loc[d, "ci_high"], g.loc[d, "n_runs"])
                                if d in g.index else "-" for d in domains])  # fmt: skip
        mean_body.append(lead + [ci_cell(g.loc[d, "mean"], g.loc[d, "mean_low"], g.loc[d, "mean_high"],
                                         g.loc[d, "n_runs"]) if d in g.index else "-" for d in domains])  # fmt: skip
    pvrs = " ".join(dict.fromkeys(" ".join(averages["pvrs"]).split()))
    head = ["Policy", "PVRs", *[DOMAIN_LABELS.get(d, d) for d in domains]]
    return (
        "\n## Averages the paper quotes: MEAN OVER PVRs OF EACH PVR'S IQM (%) [95% CI over training seeds, "
        "resampled within each task, one draw for every PVR]\n\n"
        "Each PVR's IQM per task averaged across tasks, then the mean over the pre-trained PVRs (the paper's "
        f"in-domain average: 63.1% PVR, 66.4% PVR+AFA); random-init controls left out. PVRs: {pvrs}.\n\n"
        + md_table(head, iqm_body)
        + "\n### Beside it: mean over PVRs of each PVR's MEAN success (%) (not the paper's statistic) [95% CI, "
        "the same draws]\n\n" + md_table(head, mean_body) + f"\n{FLAG_NOTE}\n"
    )
