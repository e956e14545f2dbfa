"""Stage ``analysis_report`` (tables): the attention metrics against OOD success across PVRs (the paper's Fig. 5).

Reads the metric tables (:mod:`afa.io.metrics`) and the success table of the ``report`` rule; groups the
points by where the attention comes from: the PVR's own CLS attention (raw PVR), the learned query of
AFA, and both pooled.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa.io import metrics as metrics_file
from afa.io.common import atomic_path, parse_bool, require_file
from afa.io.metrics import METRICS

__all__ = ["CORRELATION_COLUMNS", "GROUPS", "GROUP_LABELS", "GROUP_COLORS", "correlation_points", "correlations"]

CORRELATION_COLUMNS: tuple[str, ...] = (
    "group", "metric", "metric_domain", "success_domain", "method", "n", "rho", "lo", "hi", "p", "pvrs", "note",
)  # fmt: skip
#: Groups of points, by the attention source of their pooling (``afa.pooling.ATTENTION_SOURCES``).
GROUPS = {"pvr": ("pvr",), "afa": ("query",), "pooled": ("pvr", "query")}
GROUP_LABELS = {"pvr": "raw PVR", "afa": "PVR+AFA", "pooled": "overall"}
GROUP_COLORS = {"pvr": "tab:red", "afa": "tab:blue", "pooled": "0.45"}


def attention_source(pooling: str) -> str:
    from afa.pooling import get_pooling

    return get_pooling(pooling).attention_source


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

    m = metrics_file.load_metrics(metric_csvs)
    m = m[m["domain"] == metric_domain]
    m = m[m["pooling"].map(attention_source) != "none"]
    agg = {k: "mean" for k in METRICS} | {"label": "first", "random_init": "first", "task": "count"}
    pts = m.groupby(["pvr", "pooling"], as_index=False).agg(agg).rename(columns={"task": "n_runs"})
    s = pd.read_csv(require_file(success_table_csv, "rule `report` (afa.report)"))
    s = s[s["domain"] == success_domain][["pvr", "pooling", "iqm", "ci_low", "ci_high"]]
    s = s.rename(columns={"iqm": "success", "ci_low": "success_lo", "ci_high": "success_hi"})
    pts = pts.merge(s, on=["pvr", "pooling"], how="inner")
    pts["random_init"] = pts["random_init"].map(parse_bool).astype(bool)
    pts["source"] = pts["pooling"].map(attention_source)
    return pts.sort_values(["pooling", "pvr"]).reset_index(drop=True)


def correlations(
    metric_csvs: Sequence[str | os.PathLike],
    success_table_csv: str | os.PathLike,
    out_csv: str | os.PathLike,
    out_md: str | os.PathLike,
    bootstrap_reps: int = 1000,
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
        for group, sources in GROUPS.items():
            g = pts[pts["source"].isin(sources)]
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
                        r = correlation(ok[metric].to_numpy(float), ok["success"].to_numpy(float), method, bootstrap_reps, seed)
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
