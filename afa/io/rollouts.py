"""The rollout table ``results/eval/{pvr}/{pooling}/{task}/seed{seed}/rollouts.csv`` (rule ``evaluate``).

One row per rollout, columns :data:`COLUMNS`: ``success`` 0/1, ``steps`` taken, ``error`` ("" unless the
simulator raised: a failed rollout), ``scene`` (JSON of the scene applied), ``random_init`` 0/1.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from typing import Any

from afa.io.common import ArtifactError, atomic_path, parse_bool, rebuild_hint

__all__ = ["RULE", "COLUMNS", "KEY", "write_rollouts", "load_rollouts"]

RULE = "evaluate"
COLUMNS: tuple[str, ...] = ("pvr", "pooling", "task", "seed", "domain", "rollout", "success", "steps", "error",
                            "scene", "random_init")  # fmt: skip
#: The columns that identify a rollout.
KEY = ("pvr", "pooling", "task", "seed", "domain", "rollout")


def write_rollouts(path: str | os.PathLike, rows: Sequence[dict[str, Any]]) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS))
        w.writeheader()
        for r in rows:
            w.writerow(r)


def load_rollouts(paths: Sequence[str | os.PathLike]) -> Any:
    """Concatenate rollout tables into one DataFrame (typed columns); refuse missing columns and duplicates."""
    import pandas as pd

    if not paths:
        raise ValueError("no rollout tables given")
    frames = []
    for p in paths:
        if not os.path.isfile(p):
            raise FileNotFoundError(f"{p} (rollout table) is missing; {rebuild_hint(p, RULE)}")
        try:
            df = pd.read_csv(p, keep_default_na=False, dtype={"error": str, "scene": str})
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise ArtifactError(f"{p} (rollout table) cannot be parsed ({exc}); {rebuild_hint(p, RULE)}") from None
        missing = [c for c in COLUMNS if c not in df.columns]
        if missing:
            raise ArtifactError(f"{p}: missing columns {missing}; {rebuild_hint(p, RULE)}")
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    df["seed"] = df["seed"].astype(int)
    df["rollout"] = df["rollout"].astype(int)
    df["success"] = df["success"].astype(float)
    df["random_init"] = df["random_init"].map(parse_bool).astype(bool)
    dup = df.duplicated(list(KEY), keep=False)
    if dup.any():
        raise ValueError(f"duplicated rollouts in the inputs, e.g. {df.loc[dup, list(KEY)].iloc[0].to_dict()}")
    return df
