"""Size a MetaWorld study from a snapshot's own variance: the smallest paired OOD difference it can detect.

    .venv/bin/python tools/size_study.py docs/cpu-study --designs 2x3 3x5 3x6 4x5

Reads the snapshot's ``table_success_paired.csv`` (AFA minus each baseline, per PVR, with its stratified-bootstrap
interval over ``n_runs`` seeds x ``n_tasks`` tasks), turns every pre-trained PVR's OOD interval back into the
per-run sd of the paired difference (``afa.core.power.sd_from_interval``), and prints, per design (tasks x seeds),
the minimal detectable difference at 95% (two-sided) with 80% power and the 95% half-width, for the median
and the largest of those sds, per PVR and for the mean over the PVRs (whose per-run difference averages
``n_pvrs`` PVRs: its sd lies between sd / sqrt(n_pvrs), independent PVRs, and sd, identical ones).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from afa.core import power


def run_sds(snapshot: Path, domain: str = "ood") -> pd.DataFrame:
    """One row per (pre-trained PVR, baseline): the paired difference and the per-run sd its interval implies."""
    path = snapshot / "table_success_paired.csv"
    if not path.is_file():
        raise SystemExit(f"size_study: {path} is missing; pass a snapshot folder that holds the paired table")
    df = pd.read_csv(path)
    df = df[(df["domain"] == domain) & (df["n_pvrs"] == 1) & ~df["random_init"].astype(bool) & df["ci_low"].notna()]
    if df.empty:
        raise SystemExit(f"size_study: {path} has no single-PVR {domain} rows with an interval")
    sd = [power.sd_from_interval(r.ci_low, r.ci_high, int(r.n_tasks), int(r.n_runs)) for r in df.itertuples()]
    return df.assign(sd=sd)[["pvr", "baseline", "diff", "ci_low", "ci_high", "n_runs", "n_tasks", "sd"]]


def design_table(sds: np.ndarray, designs: list[tuple[int, int]], n_pvrs: int) -> str:
    med, top = float(np.median(sds)), float(np.max(sds))
    lines = [f"per-run sd of the paired OOD difference: median {100 * med:.1f}, largest {100 * top:.1f} points "
             f"(n = {len(sds)} PVR x baseline pairs)", "",
             "| tasks x seeds | runs | MDD per PVR (median sd) | MDD per PVR (largest sd) | "
             f"MDD mean over {n_pvrs} PVRs (sd / sqrt({n_pvrs}) .. median sd) | 95% half-width per PVR (median sd) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for t, s in designs:
        n = t * s
        mdd = [100 * power.min_detectable_difference(v, n) for v in (med, top, med / math.sqrt(n_pvrs))]
        half = 100 * power.interval_halfwidth(med, n)
        lines.append(f"| {t} x {s} | {n} | {mdd[0]:.1f} | {mdd[1]:.1f} | {mdd[2]:.1f} .. {mdd[0]:.1f} | {half:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("snapshot", type=Path)
    ap.add_argument("--designs", nargs="+", default=["2x3", "3x5", "3x6", "4x5", "3x8"], help="TASKSxSEEDS")
    ap.add_argument("--domain", default="ood")
    args = ap.parse_args(argv)
    designs = []
    for d in args.designs:
        try:
            t, s = (int(v) for v in d.lower().split("x"))
        except ValueError:
            ap.error(f"--designs: {d!r} is not TASKSxSEEDS (e.g. 3x5)")
        if t < 1 or t * s < 2:
            ap.error(f"--designs: {d!r} needs >= 1 task and >= 2 runs")
        designs.append((t, s))
    df = run_sds(args.snapshot, args.domain)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print()
    print(design_table(df["sd"].to_numpy(), designs, n_pvrs=df["pvr"].nunique()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
