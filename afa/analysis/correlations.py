"""Stage ``analysis_report`` (tables): the attention metrics against OOD success across PVRs (the paper's Fig. 5).

Reads the metric tables (:mod:`afa.io.metrics`), the success table of the ``report`` rule and the headers of
the PVRs' feature caches (which PVRs are ViTs: those with CLS attention). Two scopes of PVRs: ``vit``, the
paper's ("the studied ViTs", the headline), and ``all`` (the ResNets' AFA attention included). Within each
scope the points are grouped by where the attention comes from: the PVR's own CLS attention (raw PVR), the
learned query of AFA, and both pooled.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa.io import features as features_file
from afa.io import metrics as metrics_file
from afa.io.common import atomic_path, parse_bool, require_file
from afa.io.metrics import METRICS

__all__ = ["CORRELATION_COLUMNS", "GROUPS", "GROUP_LABELS", "GROUP_COLORS", "SCOPES", "SCOPE_LABELS",
           "pvr_has_attention", "correlation_points", "correlations", "critical_rho", "rerender_table", "PAPER_RHO",
           "HEADLINE"]

CORRELATION_COLUMNS: tuple[str, ...] = (
    "scope", "group", "metric", "metric_domain", "success_domain", "method", "n", "rho", "lo", "hi", "ci_method", "p",
    "p_method", "p_mc_se", "critical", "headline", "pvrs", "note",
)  # fmt: skip
#: Groups of points, by the attention source of their pooling (``afa.policy.pooling.ATTENTION_SOURCES``).
GROUPS = {"pvr": ("pvr",), "afa": ("query",), "pooled": ("pvr", "query")}
GROUP_LABELS = {"pvr": "raw PVR", "afa": "PVR+AFA", "pooled": "overall"}
GROUP_COLORS = {"pvr": "tab:red", "afa": "tab:blue", "pooled": "0.45"}
#: Which PVRs a correlation spans: the paper's ViTs (the headline), then every PVR.
SCOPES: tuple[str, ...] = ("vit", "all")
SCOPE_LABELS = {"vit": "ViT PVRs (the paper's)", "all": "all PVRs (ResNets' AFA attention included)"}


def pvr_has_attention(feature_paths: Sequence[str | os.PathLike]) -> dict[str, bool]:
    """Per PVR, whether it has CLS attention of its own (a ViT), read from its feature caches' headers.

    A cache says so by holding an ``attention`` dataset with ``num_heads`` > 0 (a CNN has neither).
    Raises ``afa.io.ArtifactError`` for an unreadable cache and ValueError when two caches of one PVR disagree.
    """
    out: dict[str, bool] = {}
    for path in feature_paths:
        header = features_file.read_header(path)
        pvr = str(header.attrs.get("pvr") or Path(path).parent.name)
        vit = bool(header.has_attention) and int(header.attrs.get("num_heads", 0) or 0) > 0
        if out.setdefault(pvr, vit) != vit:
            raise ValueError(f"feature caches of PVR {pvr!r} disagree on whether it has CLS attention ({path})")
    return out


def attention_source(pooling: str) -> str:
    from afa.policy.pooling import get_pooling

    return get_pooling(pooling).attention_source


def correlation_points(
    metric_csvs: Sequence[str | os.PathLike],
    success_table_csv: str | os.PathLike,
    metric_domain: str = "demo",
    success_domain: str = "ood",
    has_attention: dict[str, bool] | None = None,
) -> Any:
    """One point per (PVR, pooling): metrics averaged over tasks and seeds, against success IQM.

    Returns a DataFrame with ``pvr, label, random_init, pooling, n_runs`` (metric files averaged), the
    metric means (NaN for a CNN's raw PVR: no attention), ``success`` (the ``iqm`` of the success table
    in ``success_domain``: the paper's IQM per task, averaged across tasks), ``success_lo``, ``success_hi``, ``source`` and, given ``has_attention``
    (:func:`pvr_has_attention`), ``vit`` (the PVR has CLS attention of its own).

    Raises:
        ValueError: ``has_attention`` lacks a PVR of the metric tables.
    """
    import pandas as pd

    m = metrics_file.load_metrics(metric_csvs)
    m = m[m["domain"] == metric_domain]
    m = m[m["pooling"].map(attention_source) != "none"]
    agg = {k: "mean" for k in METRICS} | {"label": "first", "random_init": "first", "task": "count"}
    pts = m.groupby(["pvr", "pooling"], as_index=False).agg(agg).rename(columns={"task": "n_runs"})
    s = pd.read_csv(require_file(success_table_csv, "rule `report` (afa.report.tables)"))
    s = s[s["domain"] == success_domain][["pvr", "pooling", "iqm", "ci_low", "ci_high"]]
    s = s.rename(columns={"iqm": "success", "ci_low": "success_lo", "ci_high": "success_hi"})
    pts = pts.merge(s, on=["pvr", "pooling"], how="inner")
    pts["random_init"] = pts["random_init"].map(parse_bool).astype(bool)
    pts["source"] = pts["pooling"].map(attention_source)
    if has_attention is not None:
        missing = sorted(set(pts["pvr"]) - set(has_attention))
        if missing:
            raise ValueError(f"no feature cache says whether PVR(s) {missing} have CLS attention; pass the "
                             "analysis feature caches of every PVR of the metric tables")  # fmt: skip
        pts["vit"] = pts["pvr"].map(has_attention).astype(bool)
    return pts.sort_values(["pooling", "pvr"]).reset_index(drop=True)


def critical_rho(n: int, alpha: float = 0.05, method: str = "spearman") -> float:
    """The smallest |r| the two-sided permutation test at ``alpha`` rejects with n untied points
    (``afa.core.stats.critical_value``: Spearman from its exact permutation distribution, e.g. 0.786 at
    n = 7). NaN when no value reaches it (n <= 4). Pearson's depends on the data: a table row's ``critical``
    comes from the permutation test of its own points (``afa.core.stats.permutation_test``)."""
    from afa.core.stats import critical_value

    return critical_value(int(n), method, alpha)


# below this many points the table says how much a correlation would have to be to mean anything
FEW_POINTS = 10
#: The rows that stand for the paper's Fig. 5 numbers: ViT PVRs, raw PVR and AFA points together, on the
#: expert demonstrations; metric -> the paper's rho.
PAPER_RHO = {"mass": 0.81, "entropy": -0.87}
HEADLINE = {"scope": "vit", "group": "pooled", "metric_domain": "demo"}
METHODS = ("pearson", "spearman")


def _headline(scope: str, group: str, md: str, metric: str) -> str:
    """The label of a row that is the counterpart of a paper number ("" for the others)."""
    if (scope, group, md) != (HEADLINE["scope"], HEADLINE["group"], HEADLINE["metric_domain"]) or metric not in PAPER_RHO:
        return ""
    return f"counterpart of the paper's rho = {PAPER_RHO[metric]:.2f}"


def _row(ok: Any, metric: str, method: str, reps: int, seed: int) -> dict[str, Any]:
    """The statistics of one correlation row over the points ``ok``."""
    from afa.core.stats import correlation

    n = len(ok)
    if n < 3:
        return {"rho": math.nan, "lo": math.nan, "hi": math.nan, "p": math.nan, "p_method": "", "p_mc_se": math.nan,
                "critical": math.nan, "ci_method": "none", "note": f"n={n} < 3 points: correlation undefined"}  # fmt: skip
    r = correlation(ok[metric].to_numpy(float), ok["success"].to_numpy(float), method, reps, seed)
    row = {k: r[k] for k in ("rho", "lo", "hi", "p", "p_method", "p_mc_se", "critical", "ci_method")}
    if not math.isfinite(row["rho"]):
        return row | {"note": "constant metric or success: correlation undefined"}
    if n < FEW_POINTS:
        need = row["critical"]
        row["note"] = (f"only {n} points: p < 0.05 needs |rho| >= {need:.3f}" if math.isfinite(need) else
                       f"only {n} points: no |rho| reaches p < 0.05")  # fmt: skip
    return row


def _domain_rows(pts_md: Any, md: str, success_domain: str, reps: int, seed: int) -> list[dict[str, Any]]:
    """Every (scope, group, metric, method) row of one metric domain."""
    rows = []
    for scope, group in ((sc, gr) for sc in SCOPES for gr in GROUPS):
        pts = pts_md[pts_md["vit"]] if scope == "vit" else pts_md
        g = pts[pts["source"].isin(GROUPS[group])]
        for metric in METRICS:
            ok = g[np.isfinite(g[metric].astype(float)) & np.isfinite(g["success"].astype(float))]
            names = ";".join(f"{r.pvr}/{r.pooling}" for r in ok.itertuples())
            for method in METHODS:
                rows.append({"scope": scope, "group": group, "metric": metric, "metric_domain": md,
                             "success_domain": success_domain, "method": method, "n": len(ok), "pvrs": names,
                             "headline": _headline(scope, group, md, metric)}
                            | _row(ok, metric, method, reps, seed))  # fmt: skip
    return rows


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
    *,
    has_attention: dict[str, bool],
) -> Any:
    """Correlation of each attention metric with OOD success across PVRs.

    For every scope (:data:`SCOPES`: ``vit`` the PVRs with CLS attention of their own, as the paper's
    "studied ViTs", first; ``all`` every PVR, so a ResNet's AFA query counts too), metric
    (:data:`METRICS`), frame domain it was measured on (``demo`` is what the paper used: the expert
    demonstrations), group (``pvr`` raw PVR, ``afa`` PVR+AFA, ``pooled`` both) and method (Pearson,
    Spearman): ``afa.core.stats.correlation``: an exact permutation p-value up to 9 points (seeded Monte
    Carlo with its error above), the critical |rho| of that same permutation test, and a pair-bootstrap
    interval only from 6 points (the row's ``ci_method`` names it, or says why there is none). The
    ``headline`` column marks the rows that are the counterpart of the paper's 0.81 / -0.87
    (:data:`HEADLINE`). PVRs without attention (CNN raw PVR) are left out of that group; random-init
    controls are left out unless ``include_random_init``. Fewer than 3 points give NaN with a note.

    Args:
        has_attention: per PVR, whether it is a ViT (:func:`pvr_has_attention` of the feature caches).

    Writes ``out_csv`` (columns :data:`CORRELATION_COLUMNS`) and ``out_md`` (a Markdown table, the ViT
    scope first); returns the DataFrame.
    """
    import pandas as pd

    rows = []
    for md in metric_domains:
        pts_md = correlation_points(metric_csvs, success_table_csv, md, success_domain, has_attention)
        if not include_random_init and not pts_md.empty:
            pts_md = pts_md[~pts_md["random_init"]]
        if not pts_md.empty:
            rows += _domain_rows(pts_md, md, success_domain, bootstrap_reps, seed)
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


_SCOPE_HEADINGS = {
    "vit": "## ViT PVRs only (the paper's: \"the studied ViTs\"; the headline)",
    "all": "## All PVRs (the ResNets' AFA attention included; not in the paper)",
}


def _markdown(df: Any) -> str:
    from afa.core.stats import CORRELATION_CI_METHOD, EXACT_MAX_N, MIN_CI_POINTS

    lines = [
        "# Attention metrics vs OOD success across PVRs (the paper's Fig. 5)",
        "",
        f"p: two-sided permutation test of no association, exact (every ordering) up to {EXACT_MAX_N} points, "
        f"seeded Monte Carlo above (its standard error in the CSV's p_mc_se). 95% CI: {CORRELATION_CI_METHOD}, "
        f"only from {MIN_CI_POINTS} points (below, none: a bootstrap of so few pairs is degenerate). "
        "Critical: the smallest |rho| that reaches p <= 0.05 in the same permutation test as p (over the same "
        "orderings of these points); n/a where no ordering reaches it (every coefficient at n <= 4). Rows marked **paper** are the counterparts of the paper's rho = 0.81 (mass) and -0.87 "
        "(entropy): ViT PVRs, raw PVR and AFA points together, demonstration frames. Groups: raw PVR (its own "
        "CLS attention), PVR+AFA (the AFA query), pooled (both). A ViT is a PVR whose feature cache holds CLS "
        "attention.",
    ]
    for scope in SCOPES:
        sub = df[df["scope"] == scope] if len(df) else df
        lines += ["", _SCOPE_HEADINGS[scope], "",
                  "| metric | frames | group | method | n | rho | 95% CI | p | critical | note |",
                  "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in sub.itertuples():
            ci = f"[{_fmt(r.lo)}, {_fmt(r.hi)}]" if math.isfinite(float(r.lo)) else "none"
            mark = f"**paper** ({r.headline}) " if isinstance(r.headline, str) and r.headline else ""
            lines.append(f"| {r.metric} | {r.metric_domain} | {GROUP_LABELS.get(r.group, r.group)} | {r.method} | "
                         f"{r.n} | {_fmt(r.rho)} | {ci} | {_fmt(r.p, 3)} | {_fmt(r.critical, 3)} | "
                         f"{mark}{r.note if isinstance(r.note, str) else ''} |")  # fmt: skip
        if sub.empty:
            lines.append("| (no points: no metric file matched the success table) | | | | | | | | | |")
    return "\n".join(lines) + "\n"


def rerender_table(csv_path: str | os.PathLike, md_path: str | os.PathLike) -> Any:
    """Rewrite a committed correlation table's critical values (and its Markdown) by the permutation test's rule.

    For a snapshot without its metric tables: with n <= 4 points no ordering reaches p < 0.05 in an exact
    permutation test (the smallest p is 2 / n! >= 1/12), whatever the data, so those rows' critical value is
    none; a Pearson row of more points needs the points themselves and is refused.

    Raises:
        ValueError: a Pearson row with n >= 5 (re-run the analysis instead).
    """
    import pandas as pd

    df = pd.read_csv(csv_path)
    n = df["n"].astype(int)
    defined = np.isfinite(df["rho"].astype(float))
    bad = df[defined & (n >= 5) & (df["method"] == "pearson")]
    if len(bad):
        raise ValueError(f"{csv_path}: {len(bad)} Pearson rows of >= 5 points; their permutation critical value "
                         "needs the points: re-run rule correlations")  # fmt: skip
    few = defined & (n >= 3) & (n <= 4)
    df.loc[few, "critical"] = math.nan
    df.loc[few & (n < FEW_POINTS), "note"] = [f"only {k} points: no |rho| reaches p < 0.05" for k in n[few]]
    with atomic_path(csv_path) as tmp:
        df.to_csv(tmp, index=False)
    with atomic_path(md_path) as tmp:
        Path(tmp).write_text(_markdown(df))
    return df
