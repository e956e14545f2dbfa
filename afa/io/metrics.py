"""The attention-metric table ``results/analysis/metrics/{pvr}/{pooling}/{task}/seed{seed}.csv``
(rule ``attention_metrics``).

One row per frame domain (plus ``ood`` = the paper's OOD domains pooled and ``all``), columns
:data:`COLUMNS`. ``attention`` names where the attention comes from (``pvr`` the PVR's own CLS attention,
``query`` a pooling's learned query, ``none``); ``mass_distractors`` is the attention mass on distractor
pixels, averaged over the frames that show a distractor (NaN in a domain without any); where it is ``none`` the metric columns are empty and
``note`` says why.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from afa.io.common import ArtifactError, atomic_path, parse_bool, rebuild_hint

__all__ = ["RULE", "COLUMNS", "METRICS", "write_metrics", "load_metrics"]

RULE = "attention_metrics"
#: The per-frame predictors.
METRICS: tuple[str, ...] = ("mass", "entropy", "jaccard")
COLUMNS: tuple[str, ...] = (
    "pvr", "label", "random_init", "pooling", "task", "seed", "domain", "n_frames", "attention", "heads",
    "mask_source", "mass", "mass_sd", "mass_robot", "mass_object", "mass_distractors", "entropy", "entropy_sd", "jaccard",
    "jaccard_sd", "mass_per_head", "entropy_per_head", "note",
)  # fmt: skip


def write_metrics(path: str | os.PathLike, rows: Sequence[dict[str, Any]]) -> None:
    import pandas as pd

    df = pd.DataFrame(list(rows)).reindex(columns=list(COLUMNS))
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False)


def load_metrics(paths: Sequence[str | os.PathLike]) -> Any:
    """Concatenate metric tables (``random_init`` a bool column); an empty list gives an empty table."""
    import pandas as pd

    frames = []
    for p in paths:
        if not os.path.isfile(p):
            raise FileNotFoundError(f"{p} (attention metrics) is missing; {rebuild_hint(p, RULE)}")
        df = pd.read_csv(p, keep_default_na=True)
        missing = [c for c in COLUMNS if c not in df.columns]
        if missing:
            raise ArtifactError(f"{p}: missing columns {missing}; {rebuild_hint(p, RULE)}")
        frames.append(df)
    if not frames:
        return pd.DataFrame(columns=list(COLUMNS))
    df = pd.concat(frames, ignore_index=True)
    df["random_init"] = df["random_init"].map(parse_bool).astype(bool)
    return df
