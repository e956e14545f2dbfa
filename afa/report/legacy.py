"""Re-render the success tables of a snapshot that kept no raw results, from its committed CSVs.

What can be redone without the runs, and is: every cell's flag by the one rule
(``afa.core.stats.interval_flag``, through ``ci_cell``), the Markdown of every table, Fig. 4, and the
``pvrs`` each average holds. What cannot, and is withdrawn: the intervals of averages over several PVRs (the
paired "mean over pre-trained PVRs" rows, the averages table), which were drawn per PVR independently and
are too narrow where runs share seeds; their values (means of per-PVR values) stay exact. The intervals of
single-PVR rows are kept: one block's draws are the same as before (``afa.core.stats.paired_bootstrap``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from afa.core import stats
from afa.io import atomic_path

__all__ = ["WITHDRAWN", "RERENDER_NOTE", "rerender_tables"]

#: The flag of an interval that was withdrawn.
WITHDRAWN = "interval withdrawn: drawn per PVR independently, not redrawable without the raw runs"
#: What a table re-rendered from its CSVs says of itself.
RERENDER_NOTE = (
    "\nRe-rendered from this snapshot's committed CSVs (`python -m afa.report rerender SNAPSHOT --from-tables`): "
    "the snapshot kept no raw per-run results. Flags by the current rule. (no CI): the interval of an average "
    "over several PVRs is withdrawn; it had been drawn for each PVR independently, which is too narrow where "
    "the PVRs' runs share seeds (layouts, scenes, action noise), and cannot be redrawn with one shared draw "
    "without the runs. The values themselves (means of per-PVR values) are exact; single-PVR intervals are "
    "unchanged (one PVR's draws are the same).\n"
)
_PAIRED_CI = ("ci_low", "ci_high", "ratio_low", "ratio_high")
_AVERAGE_CI = ("ci_low", "ci_high", "mean_low", "mean_high")


def _read(path: Path) -> Any:
    import pandas as pd

    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: a snapshot's tables are re-rendered from its CSVs")
    df = pd.read_csv(path, keep_default_na=False, na_values=[""])
    if "flag" in df.columns:
        df["flag"] = df["flag"].fillna("").astype(str)
    if "random_init" in df.columns:
        df["random_init"] = df["random_init"].astype(str).str.lower().isin(["true", "1"])
    return df


def _reflag(df: Any, lo: str, hi: str) -> Any:
    df["flag"] = [WITHDRAWN if f == WITHDRAWN else stats.interval_flag(int(n), a, b)
                  for f, n, a, b in zip(df["flag"], df["n_runs"], df[lo], df[hi])]  # fmt: skip
    return df


def _withdraw(df: Any, cols: tuple[str, ...], rows: Any) -> Any:
    for c in cols:
        df.loc[rows, c] = np.nan
    df.loc[rows, "flag"] = WITHDRAWN
    return df


def _paired(paired: Any, averages: Any) -> Any:
    from afa.report.comparisons import MEAN_PVRS, PAIRED_COLUMNS

    if "pvrs" not in paired.columns:  # older tables: a single PVR holds itself, the mean the averaged PVRs
        real = {d: g["pvrs"].iloc[0] for d, g in averages.groupby("domain")} if len(averages) else {}
        paired["pvrs"] = [real.get(d, "") if p == MEAN_PVRS else p for p, d in zip(paired["pvr"], paired["domain"])]
        multi = paired["pvr"] == MEAN_PVRS
        if (paired.loc[multi, "pvrs"].str.split().str.len() != paired.loc[multi, "n_pvrs"]).any():
            raise ValueError("the paired table's mean rows do not average the PVRs of the averages table")
    paired = _withdraw(paired, _PAIRED_CI, paired["n_pvrs"] > 1)
    return _reflag(paired, "ci_low", "ci_high").reindex(columns=list(PAIRED_COLUMNS))


def _write_csv(df: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.6g")


def rerender_tables(snapshot: Path, out: Path, reps: int, paths: dict[str, str | os.PathLike]) -> list[Path]:
    """Rewrite the success CSVs, Markdown and Fig. 4 of ``snapshot`` into ``paths`` (keys of ``SUCCESS_FILES``)."""
    from afa.report.common import AGG_DOMAINS, ALL_OOD
    from afa.report.comparisons import averages_markdown, paired_markdown
    from afa.report.figures import plot_results
    from afa.report.tables import _per_task_markdown, _table_markdown

    names = {k: Path(v).name for k, v in paths.items()}
    table = _reflag(_read(snapshot / names["out_csv"]), "ci_low", "ci_high")
    per_task = _read(snapshot / names["out_per_task_csv"])
    averages = _read(snapshot / names["out_averages_csv"])
    paired = _paired(_read(snapshot / names["out_paired_csv"]), averages)
    averages = _reflag(_withdraw(averages, _AVERAGE_CI, averages["n_pvrs"] > 1), "ci_low", "ci_high")
    present = list(dict.fromkeys(table["domain"]))
    agg = {d: AGG_DOMAINS[d] for d in AGG_DOMAINS if d in present}
    if ALL_OOD in present:
        agg[ALL_OOD] = tuple(sorted(d for d in present if d not in ("id", "ood", ALL_OOD)))  # as agg_domains
    for key, df in (("out_csv", table), ("out_paired_csv", paired), ("out_averages_csv", averages),
                    ("out_per_task_csv", per_task)):  # fmt: skip
        _write_csv(df, Path(paths[key]))
    with atomic_path(paths["out_md"]) as tmp:
        Path(tmp).write_text(_table_markdown(table, reps, agg) + paired_markdown(paired) + averages_markdown(averages)
                             + RERENDER_NOTE)  # fmt: skip
    with atomic_path(paths["out_per_task_md"]) as tmp:
        Path(tmp).write_text(_per_task_markdown(per_task))
    plot_results(paths["out_csv"], paths["out_fig"])
    return [Path(p) for p in paths.values()]
