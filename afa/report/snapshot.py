"""Study snapshots (``docs/cpu-study/`` ...): their raw per-run results and the re-render of their tables.

Rule ``report`` writes, beside the success tables, ``reports/runs.csv``: every rollout of every run (the
rollout tables' columns :data:`afa.io.rollouts.COLUMNS`: PVR, pooling, task, seed, domain, rollout, success,
...), concatenated in the report's input order, with a ``commit`` column (the checkout's commit when the
report ran, ``+dirty`` when its code differed from it). A snapshot that carries it re-renders every success
table and Fig. 4 without a simulator or a model::

    python -m afa.report rerender docs/cpu-study

byte for byte what rule ``report`` wrote from the same rollouts (:func:`render_success` is what both call).

Snapshots made before the raw results were kept have only their tables: ``--from-tables`` re-renders their
Markdown from the committed CSVs with the current flagging rule, and withdraws (prints ``(no CI)``) the
intervals of averages over several PVRs, which were drawn per PVR independently before the draws were
shared (:func:`afa.core.stats.shared_seed_draws`) and cannot be redrawn without the runs.
"""

from __future__ import annotations

import csv
import os
import re
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from afa.io import atomic_path
from afa.io.rollouts import COLUMNS as ROLLOUT_COLUMNS

__all__ = ["RUNS_NAME", "RUN_COLUMNS", "SUCCESS_FILES", "source_commit", "write_runs", "render_success", "rerender",
           "rerender_from_tables"]  # fmt: skip

#: The raw per-run results of a report or a snapshot.
RUNS_NAME = "runs.csv"
RUN_COLUMNS: tuple[str, ...] = (*ROLLOUT_COLUMNS, "commit")
#: What :func:`render_success` writes: argument name -> file name in a report folder.
SUCCESS_FILES = {"out_csv": "table_success.csv", "out_md": "table_success.md",
                 "out_per_task_csv": "table_success_per_task.csv", "out_per_task_md": "table_success_per_task.md",
                 "out_paired_csv": "table_success_paired.csv", "out_averages_csv": "table_success_averages.csv",
                 "out_fig": "fig_results.pdf"}  # fmt: skip


def source_commit(root: str | os.PathLike = ".") -> str:
    """The git commit of the checkout at ``root``, ``+dirty`` if its afa/ or workflow/ differ; "unknown" outside git."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True, timeout=30).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "afa", "workflow"],
                               capture_output=True, text=True, check=True, timeout=30).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{head}+dirty" if dirty else head


def write_runs(rollout_csvs: Sequence[str | os.PathLike], out_csv: str | os.PathLike, commit: str) -> None:
    """Concatenate the rollout tables into ``out_csv`` (columns :data:`RUN_COLUMNS`), their text kept as is."""
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(RUN_COLUMNS))
        w.writeheader()
        for p in rollout_csvs:
            with open(p, newline="") as g:
                for row in csv.DictReader(g):
                    w.writerow({c: row.get(c, "") for c in ROLLOUT_COLUMNS} | {"commit": commit})


def render_success(rollout_csvs: Sequence[str | os.PathLike], out_dir: str | os.PathLike, reps: int,
                   seed: int = 0, **paths: str | os.PathLike) -> Any:  # fmt: skip
    """The success tables and Fig. 4 (:data:`SUCCESS_FILES`, in ``out_dir`` unless ``paths`` names a file)."""
    from afa.report.figures import plot_results
    from afa.report.tables import aggregate

    out = {k: Path(paths.get(k, Path(out_dir) / name)) for k, name in SUCCESS_FILES.items()}
    fig = out.pop("out_fig")
    table = aggregate(rollout_csvs, bootstrap_reps=reps, seed=seed, **out)
    plot_results(out["out_csv"], fig)
    return table


def _recorded_reps(snapshot: Path) -> int | None:
    md = snapshot / SUCCESS_FILES["out_md"]
    m = re.search(r"(\d+) bootstrap replicates", md.read_text()) if md.is_file() else None
    return int(m[1]) if m else None


def rerender(snapshot: str | os.PathLike, out_dir: str | os.PathLike | None = None, reps: int | None = None) -> list[Path]:
    """Re-render a snapshot's success tables and Fig. 4 from its ``runs.csv`` (into ``out_dir``, default itself).

    ``reps`` defaults to the number of replicates the snapshot's ``table_success.md`` states (2000 if none).

    Raises:
        FileNotFoundError: the snapshot has no ``runs.csv`` (then only ``--from-tables`` is possible).
    """
    snapshot = Path(snapshot)
    runs = snapshot / RUNS_NAME
    if not runs.is_file():
        raise FileNotFoundError(
            f"{runs} is missing: this snapshot holds no raw per-run results, so its intervals cannot be redrawn. "
            "Re-run the study (rule report writes reports/runs.csv) or re-render its Markdown from its tables "
            f"with `python -m afa.report rerender {snapshot} --from-tables`"
        )
    reps = reps or _recorded_reps(snapshot) or 2000
    out = Path(out_dir) if out_dir is not None else snapshot
    out.mkdir(parents=True, exist_ok=True)
    render_success([runs], out, reps)
    return [out / name for name in SUCCESS_FILES.values()]


def rerender_from_tables(snapshot: str | os.PathLike, out_dir: str | os.PathLike | None = None) -> list[Path]:
    """Re-render a snapshot without ``runs.csv`` from its committed success CSVs (see the module docstring)."""
    from afa.report.legacy import rerender_tables

    snapshot = Path(snapshot)
    reps = _recorded_reps(snapshot)
    if reps is None:
        raise ValueError(f"{snapshot / SUCCESS_FILES['out_md']} does not state its bootstrap replicates")
    out = Path(out_dir) if out_dir is not None else snapshot
    out.mkdir(parents=True, exist_ok=True)
    return rerender_tables(snapshot, out, reps, {k: out / v for k, v in SUCCESS_FILES.items()})
