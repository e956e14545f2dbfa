"""Stage (rule ``report``, with :mod:`afa.report.tables`): the paper's Fig. 4 from ``reports/table_success.csv``."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from afa.core.stats import FEW_SEEDS
from afa.io import atomic_path, display_label, parse_bool
from afa.report.common import ALL_OOD, DOMAIN_LABELS, FLAG_MARK, pooling_label, pooling_order
from afa.report.tables import TABLE_COLUMNS

__all__ = ["plot_results"]

# --------------------------------------------------------------------------------------------------
# Fig. 4
# --------------------------------------------------------------------------------------------------
#: Okabe-Ito colours (colour-blind safe): in-domain dark blue, out-of-domain orange.
_DOMAIN_COLOURS = {"id": "#0072B2", "ood": "#E69F00", "lighting": "#CC79A7", "texture": "#009E73",
                   ALL_OOD: "#D55E00", "distractors": "#56B4E9", "camera": "#F0E442", "combined": "#000000"}  # fmt: skip


def plot_results(table_csv: str | os.PathLike, out_pdf: str | os.PathLike,
                 domains: Sequence[str] = ("id", "ood", ALL_OOD),
                 ncols: int | None = None) -> None:  # fmt: skip
    """The paper's Fig. 4: per PVR, ID and OOD success (IQM per task averaged across tasks, 95% CI) of its policies.

    One panel per PVR (in the table's order), grouped bars per policy (PVR, PVR+TL, PVR+SS, PVR+AFA), one
    bar per domain with its interval as a whisker and the IQM printed above it (with a dagger where the
    interval is flagged: degenerate or from <= 3 seeds). Random-init controls carry "(random init)" in their
    panel title and hatched bars. Written as a vector PDF.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = _read_table(table_csv)
    domains = [d for d in domains if d in set(table["domain"])]
    if not domains:
        raise ValueError(f"{table_csv} has none of the domains to plot")
    pvrs = list(dict.fromkeys(table["pvr"]))
    poolings = pooling_order(table["pooling"])
    n = len(pvrs)
    ncols = ncols or min(n, 4)
    nrows = -(-n // ncols)
    panel_w = 0.75 + 0.62 * len(poolings) * len(domains) / 2
    with plt.rc_context({"font.size": 8, "axes.titlesize": 9, "pdf.fonttype": 42, "ps.fonttype": 42,
                         "axes.spines.top": False, "axes.spines.right": False, "hatch.linewidth": 0.6}):  # fmt: skip
        fig, axes = plt.subplots(nrows, ncols, figsize=(panel_w * ncols, 2.35 * nrows + 0.55), sharey=True,
                                 squeeze=False)  # fmt: skip
        for k, pvr in enumerate(pvrs):
            _panel(axes[k // ncols, k % ncols], table[table["pvr"] == pvr], poolings, domains, first=k % ncols == 0)
        for k in range(n, nrows * ncols):
            axes[k // ncols, k % ncols].set_axis_off()
        lines = _legend_and_note(fig, table, domains)
        height = fig.get_figheight()  # the note's lines (~0.11 in each at 6.5 pt) stay below the axes
        fig.tight_layout(rect=(0, min(0.3, (0.11 * lines + 0.04) / height), 1, 0.93))
        with atomic_path(out_pdf) as tmp:
            fig.savefig(tmp, metadata={"CreationDate": None})  # no timestamp: the same table gives the same bytes
        plt.close(fig)


def _read_table(table_csv: str | os.PathLike):
    import pandas as pd

    table = pd.read_csv(table_csv, keep_default_na=False, na_values=[""])
    missing = [c for c in TABLE_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"{table_csv}: missing columns {missing}; it is made by rule report (afa.report.tables.aggregate)")
    table["random_init"] = table["random_init"].map(parse_bool).astype(bool)
    table["flag"] = table["flag"].fillna("").astype(str)
    return table


def _panel(ax, sub, poolings: list[str], domains: list[str], first: bool) -> None:
    """One PVR's grouped bars with whiskers and printed values."""
    rand = bool(sub["random_init"].iloc[0])
    width = 0.8 / len(domains)
    x = np.arange(len(poolings))
    for j, domain in enumerate(domains):
        d = sub[sub["domain"] == domain].set_index("pooling").reindex(poolings)
        y = 100 * d["iqm"].to_numpy(dtype=float)
        lo = 100 * d["ci_low"].to_numpy(dtype=float)
        hi = 100 * d["ci_high"].to_numpy(dtype=float)
        flags = d["flag"].fillna("").astype(str).to_numpy()
        xs = x + (j - (len(domains) - 1) / 2) * width
        ax.bar(xs, y, width * 0.92, color=_DOMAIN_COLOURS.get(domain, f"C{j}"),
               edgecolor="white" if rand else "none", hatch="////" if rand else None, linewidth=0)  # fmt: skip
        ax.errorbar(xs, y, yerr=[y - lo, hi - y], fmt="none", ecolor="black", elinewidth=0.8, capsize=1.8)
        for xi, yi, hi_i, fl in zip(xs, y, hi, flags):
            if np.isfinite(yi):
                ax.text(xi, min(hi_i, 100) + 1.5, f"{yi:.0f}{FLAG_MARK if fl else ''}", ha="center", va="bottom",
                        fontsize=6)  # fmt: skip
    title = display_label(str(sub["label"].iloc[0]), rand)
    ax.set_title(title, color="0.35" if rand else "black", fontstyle="italic" if rand else "normal")
    ax.set_xticks(x, [pooling_label(p) for p in poolings], rotation=0)
    ax.tick_params(axis="x", length=0, labelsize=7)
    ax.set_ylim(0, 109)
    ax.set_yticks([0, 25, 50, 75, 100])
    ax.grid(axis="y", color="0.9", linewidth=0.6)
    ax.set_axisbelow(True)
    if first:
        ax.set_ylabel("Success rate (%)")


def _legend_and_note(fig, table, domains: list[str]) -> int:
    """The legend above the panels and the note below them, wrapped to the figure's width; returns its lines."""
    import textwrap

    from matplotlib.patches import Patch

    handles = [Patch(color=_DOMAIN_COLOURS.get(d, f"C{j}"), label=DOMAIN_LABELS.get(d, d)) for j, d in enumerate(domains)]
    if table["random_init"].any():
        handles.append(Patch(facecolor="0.6", edgecolor="white", hatch="////", label="random-init control"))
    n_runs = int(table["n_runs"].max())
    n_tasks = int(table["n_tasks"].max())
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), frameon=False, bbox_to_anchor=(0.5, 1.0))
    flagged = f"; {FLAG_MARK}: interval degenerate or from <= {FEW_SEEDS} seeds" if (table["flag"] != "").any() else ""
    note = (f"IQM per task over {n_runs} seeds, averaged across {n_tasks} task{'s' if n_tasks != 1 else ''}; "
            "whiskers: 95% CI over training seeds (stratified bootstrap). OOD: randomised lighting and table "
            "textures" + ("; All OOD: every non-ID family evaluated" if ALL_OOD in domains else "") + flagged + ".")
    # ~20 characters an inch at 6.5 pt (a character is ~0.5 em wide): no line runs past the page's edges
    wrapped = textwrap.wrap(note, width=max(40, int(18 * fig.get_figwidth())))
    fig.text(0.5, 0.005, "\n".join(wrapped), ha="center", va="bottom", fontsize=6.5, color="0.3")
    return len(wrapped)
