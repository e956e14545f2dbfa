"""Golden hashes of a run: the sha256 of each stage's outputs, in the order the DAG makes them.

A run made under the same golden key (``afa.core.fingerprint.golden_key``: architecture, numeric mode, library
versions) as the golden file must give the same bits stage by stage; the first stage that differs is where
two machines (or two commits) part. Under another key the bits are not promised, and the comparison falls
back to the success table: each cell within the golden run's interval.

    python -m afa.core.golden write RUN_DIR GOLDEN.json   # record a run (a tiny run: tests/golden/tiny.json)
    python -m afa.core.golden check RUN_DIR GOLDEN.json   # compare a run with it, naming the first stage

Torch-free (hashlib, csv, json): it reads files, never the objects in them.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["STAGES", "Comparison", "compare", "file_sha256", "read_golden", "stage_hashes", "write_golden"]

# (stage, glob patterns under the run folder), in DAG order: a stage's outputs depend only on earlier ones.
# One policy per (PVR, pooling): the first seed's, and its rollouts with their frame strip (the rollouts' CSV
# holds success and steps only; the strip shows where the policy moved the arm). The report's PDF figures are
# left out: they draw the tables (and the demos' renders), and matplotlib stamps a PDF with its date.
STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("demos", ("results/demos/*.h5",)),
    ("features", ("results/features/*/*.h5",)),
    ("policies", ("results/policies/*/*/*/seed0/policy.pt", "results/policies/*/*/*/seed0/train_curve.csv")),
    ("rollouts", ("results/eval/*/*/*/seed0/rollouts.csv", "results/eval/*/*/*/seed0/frames.png")),
    ("analysis", ("results/analysis/frames/*.h5", "results/analysis/masks/*/*.h5",
                  "results/analysis/features/*/*.h5", "results/analysis/metrics/*/*/*/seed0.csv")),
    ("tables", ("reports/table_*.csv", "reports/table_*.md")),
)  # fmt: skip
CELL_KEYS = ("pvr", "pooling", "domain")


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def stage_hashes(run_dir: str | Path) -> dict[str, dict[str, str]]:
    """{stage: {path relative to the run: sha256}} of a run's outputs (a stage with no file is empty)."""
    run = Path(run_dir)
    out: dict[str, dict[str, str]] = {}
    for stage, patterns in STAGES:
        files = sorted({p for pattern in patterns for p in run.glob(pattern) if p.is_file()})
        out[stage] = {p.relative_to(run).as_posix(): file_sha256(p) for p in files}
    return out


def _cells(table_csv: Path) -> dict[str, dict[str, float]]:
    """The success table's cells: "pvr/pooling/domain" -> {iqm, ci_low, ci_high}."""
    with open(table_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    return {
        "/".join(r[k] for k in CELL_KEYS): {k: float(r[k]) for k in ("iqm", "ci_low", "ci_high")} for r in rows
    }


def write_golden(run_dir: str | Path, golden: str | Path) -> dict[str, Any]:
    """Record a run: its golden key (from its results/fingerprint.json), its stage hashes and its cells."""
    run = Path(run_dir)
    fp = json.loads((run / "results/fingerprint.json").read_text())
    from afa.core.fingerprint import golden_key

    record = {
        "about": "sha256 of each stage's outputs of one run (afa.core.golden); remake with "
        "`python -m afa.core.golden write RUN_DIR FILE` after a change that is meant to move the bits",
        "key": golden_key(fp),
        "cpu": fp.get("cpu"),
        "stages": stage_hashes(run),
        "cells": _cells(run / "reports/table_success.csv"),
    }
    Path(golden).write_text(json.dumps(record, indent=1, sort_keys=False) + "\n")
    return record


def read_golden(golden: str | Path) -> dict[str, Any]:
    return json.loads(Path(golden).read_text())


@dataclass(frozen=True)
class Comparison:
    """The outcome of comparing a run with a golden record.

    Attributes:
        exact: True where the golden key matches (bits compared), False where it fell back to the cells.
        key_diff: the golden-key entries that differ ({name: (golden, run)}), the reason for a fallback.
        first_stage: the first stage (DAG order) whose hashes differ, or None.
        differing: that stage's files that differ, are missing, or are new (path -> reason).
        cells_outside: in the fallback, the cells outside the golden interval ("pvr/pooling/domain" -> why).
    """

    exact: bool
    key_diff: dict[str, tuple[Any, Any]]
    first_stage: str | None
    differing: dict[str, str]
    cells_outside: dict[str, str]

    @property
    def ok(self) -> bool:
        return (self.first_stage is None) if self.exact else not self.cells_outside

    def message(self) -> str:
        if self.exact and self.first_stage is None:
            return "every stage byte-identical to the golden run"
        if self.exact:
            files = "\n  ".join(f"{p}: {why}" for p, why in sorted(self.differing.items()))
            return f"first stage that differs: {self.first_stage}\n  {files}"
        why = ", ".join(f"{k} {g!r} (golden) vs {r!r} (this run)" for k, (g, r) in self.key_diff.items())
        head = f"not comparable bit for bit ({why}): compared the success table's cells with the golden intervals"
        if not self.cells_outside:
            return head + ": every cell inside"
        return head + ":\n  " + "\n  ".join(f"{c}: {w}" for c, w in sorted(self.cells_outside.items()))


def compare(run_dir: str | Path, golden: Mapping[str, Any], fp: Mapping[str, Any] | None = None) -> Comparison:
    """Compare a run with a golden record: stage by stage where the golden keys agree, else by the cells.

    Args:
        run_dir: the run folder (results/, reports/).
        golden: the record (:func:`read_golden`).
        fp: the run's fingerprint (default: its results/fingerprint.json).
    """
    from afa.core.fingerprint import golden_key

    run = Path(run_dir)
    fp = json.loads((run / "results/fingerprint.json").read_text()) if fp is None else fp
    key = golden_key(fp)
    key_diff = {k: (v, key.get(k)) for k, v in golden["key"].items() if key.get(k) != v}
    if not key_diff:
        ours = stage_hashes(run)
        for stage, _ in STAGES:
            want, got = golden["stages"].get(stage, {}), ours.get(stage, {})
            if want != got:
                diff = {p: "differs" for p in want.keys() & got.keys() if want[p] != got[p]}
                diff.update({p: "missing in this run" for p in want.keys() - got.keys()})
                diff.update({p: "not in the golden run" for p in got.keys() - want.keys()})
                return Comparison(True, {}, stage, diff, {})
        return Comparison(True, {}, None, {}, {})
    cells = _cells(run / "reports/table_success.csv")
    outside = {}
    for cell, g in golden["cells"].items():
        if cell not in cells:
            outside[cell] = "missing in this run"
        elif not g["ci_low"] <= cells[cell]["iqm"] <= g["ci_high"]:
            outside[cell] = f"IQM {cells[cell]['iqm']:g} outside the golden [{g['ci_low']:g}, {g['ci_high']:g}]"
    return Comparison(False, key_diff, None, {}, outside)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("action", choices=["write", "check"])
    p.add_argument("run_dir")
    p.add_argument("golden")
    args = p.parse_args(argv)
    if args.action == "write":
        record = write_golden(args.run_dir, args.golden)
        print(f"{args.golden}: {sum(map(len, record['stages'].values()))} files in {len(record['stages'])} stages")
        return 0
    result = compare(args.run_dir, read_golden(args.golden))
    print(result.message())
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
