"""What every table of the report shares: domains, labels, interval notes and Markdown cells."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from afa.core.stats import FEW_SEEDS

__all__ = ["AGG_DOMAINS", "ALL_OOD", "DOMAIN_LABELS", "INTERVALS_NOTE", "FLAG_MARK", "FLAG_NOTE", "NO_CI", "agg_domains",
           "pooling_label", "pooling_order", "pvr_label", "fmt_pct", "ci_cell", "md_table"]  # fmt: skip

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
INTERVALS_NOTE = (
    "Intervals: 95% percentile stratified bootstrap, seeds resampled with replacement within each task; an "
    "average over PVRs or a paired difference applies one draw of seeds to every PVR and both poolings (runs "
    "of one seed share layouts, scenes and action noise). They cover the run-to-run variation at these tasks, PVRs "
    "and rollout counts: the training seed and what is drawn with it (object layouts of every domain, "
    "scenes, action noise). They do not cover the choice of tasks or of PVRs, nor the finite number of "
    "rollouts per run beyond what the seeds show."
)
#: Marks an interval that must not be read as certainty (``afa.core.stats.interval_flag``).
FLAG_MARK = "\u2020"
FLAG_NOTE = (f"{FLAG_MARK}: the interval is degenerate (every resample gave the same value) or rests on <= "
             f"{FEW_SEEDS} seeds per task (too few for a bootstrap interval); it shows how few runs there are, not that the "
             "value is certain, and does not show a difference.")  # fmt: skip


def pvr_label(name: str) -> str:
    """The registry's display label of a PVR (e.g. "DINOv2 ViT-B/14"); the name if it is not registered."""
    from afa.baselines import BASELINE_PVR

    if name == BASELINE_PVR:
        return "LeRobot policy (own ResNet-18)"
    try:
        from afa.pvr import get_spec

        return str(get_spec(name).label)
    except Exception:  # noqa: BLE001 - a label is cosmetic; never fail a report on it
        return name


def pooling_label(name: str) -> str:
    """A pooling's display label, owned by the pooling (the paper's: "PVR", "PVR+AFA"), or a LeRobot baseline's."""
    from afa.baselines import baseline_label, is_baseline
    from afa.policy.pooling import get_pooling

    return baseline_label(name) if is_baseline(name) else get_pooling(name).label


def pooling_order(values: Sequence[str]) -> list[str]:
    """The poolings present, in the paper's order (each pooling's ``paper_order``), the LeRobot baselines last."""
    from afa.baselines import is_baseline
    from afa.policy.pooling import get_pooling

    seen = list(dict.fromkeys(values))
    return sorted(seen, key=lambda p: (is_baseline(p), 0 if is_baseline(p) else get_pooling(p).paper_order,
                                       seen.index(p)))  # fmt: skip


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


def fmt_pct(v: float) -> str:
    return f"{100 * v:.1f}" if np.isfinite(v) else "-"


#: The cell text of a value whose interval is not given (not computable from what the table holds).
NO_CI = "(no CI)"


def ci_cell(v: float, lo: float, hi: float, n_runs: int, pct: bool = True) -> str:
    """``v [lo, hi]`` in percent (or 2 decimals), with :data:`FLAG_MARK` where the one flagging rule
    (``afa.core.stats.interval_flag``: <= ``FEW_SEEDS`` seeds per task, or a degenerate interval) flags it.

    ``n_runs`` (seeds per task) is required, so that no table prints an interval without that rule. A
    value without an interval (``lo``/``hi`` NaN) is ``v (no CI)``.
    """
    from afa.core.stats import interval_flag

    f = fmt_pct if pct else (lambda x: "-" if not np.isfinite(x) else f"{x:.2f}")
    if not np.isfinite(v):
        return "-"
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return f"{f(v)} {NO_CI}"
    return f"{f(v)} [{f(lo)}, {f(hi)}]" + (FLAG_MARK if interval_flag(int(n_runs), lo, hi) else "")


def md_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"
