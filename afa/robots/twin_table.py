"""Table II's counterpart for a simulated tabletop twin, one writer for every world.

``twin_table`` writes a world's table (``reports/table_real_world.md`` for the SO-101 twin,
``reports/table_real_world_push.md`` for the pushing twin): per (PVR, pooling) and domain the mean score in
percent over seeds x rollouts with a 95% stratified-bootstrap interval (rollouts resampled within each seed),
the world's own columns, the paper's numbers beside; each cell's per-seed scores; and the paired difference
PVR+AFA - PVR per domain. Every interval goes through the project's one flag rule
(``afa.core.stats.interval_flag``): a dagger marks it, and the caption says why, only where it applies.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from afa.io import atomic_path, require_file

__all__ = ["twin_table", "paired_difference", "flag", "METHOD_LABEL", "DOMAIN_ORDER"]

#: The poolings' labels in Table II.
METHOD_LABEL = {"global": "PVR", "afa": "PVR+AFA"}
DOMAIN_ORDER = ("id", "distractors", "lighting", "ood")


def flag(n_seeds: int, lo: float, hi: float) -> str:
    """The dagger of a flagged interval (``afa.core.stats.interval_flag``), else ""."""
    from afa.core.stats import interval_flag

    return "\u2020" if interval_flag(n_seeds, lo, hi) else ""


def _reasons(cells: Sequence[tuple[int, float, float]]) -> list[str]:
    from afa.core.stats import interval_flag

    return sorted({r for n, lo, hi in cells for r in interval_flag(n, lo, hi).split("; ") if r})


def _cell(grp: Any, reps: int, seed: int) -> tuple[float, float, float, int]:
    from afa.core.stats import mean_score, stratified_bootstrap_ci

    mat = grp.pivot_table(index="rollout", columns="seed", values="score").dropna().to_numpy() * 100
    lo, hi = stratified_bootstrap_ci(mat, mean_score, reps=reps, seed=seed)
    return float(mat.mean()), lo, hi, int(mat.size)


def paired_difference(df: Any, pvr: str, domain: str, reps: int = 2000, seed: int = 0,
                      a: str = "afa", b: str = "global") -> dict[str, Any] | None:
    """``a`` - ``b`` in one domain, paired by (seed, rollout): the same scene for both (``sample_layout``).

    Mean difference in points, a stratified-bootstrap interval (pairs resampled within each seed) and the
    exact two-sided sign-flip p-value of the pairs (``afa.core.stats.sign_flip_pvalue``). Refuses, naming
    them, when the two poolings do not hold the same (seed, rollout) pairs. None when either is absent.
    """
    from afa.core.stats import mean_score, sign_flip_pvalue, stratified_bootstrap_ci

    sub = df[(df["pvr"] == pvr) & (df["domain"] == domain)]
    sides = {p: sub[sub["pooling"] == p].set_index(["seed", "rollout"])["score"] for p in (a, b)}
    if any(s.empty for s in sides.values()):
        return None
    ka, kb = set(sides[a].index), set(sides[b].index)
    if ka != kb:
        missing = sorted(ka ^ kb)[:5]
        raise ValueError(f"{pvr} {domain}: {a} and {b} were not rolled out on the same (seed, rollout) scenes; "
                         f"unpaired: {missing}; re-run the eval rule for both")
    diff = (sides[a] - sides[b].reindex(sides[a].index)).rename("d").reset_index()
    mat = diff.pivot_table(index="rollout", columns="seed", values="d").to_numpy() * 100
    lo, hi = stratified_bootstrap_ci(mat, mean_score, reps=reps, seed=seed)
    return {"pvr": pvr, "domain": domain, "difference": float(mat.mean()), "ci_low": lo, "ci_high": hi,
            "p_sign_flip": sign_flip_pvalue(diff["d"].to_numpy()), "n_pairs": int(mat.size),
            "n_seeds": int(diff["seed"].nunique())}


def _cells(world: Any, df: Any, reps: int, seed: int) -> Any:
    import pandas as pd

    rows = []
    for (pvr, pooling, domain), grp in df.groupby(["pvr", "pooling", "domain"], sort=True):
        m, lo, hi, n = _cell(grp, reps, seed)
        per_seed = grp.groupby("seed")["score"].mean() * 100
        rows.append({"pvr": pvr, "pooling": pooling, "domain": domain, "score": m, "ci_low": lo, "ci_high": hi,
                     "n_rollouts": n, "n_seeds": grp["seed"].nunique(), **world.table_extras(grp),
                     "per_seed": " / ".join(f"{v:.1f}" for v in per_seed), "paper": world.paper.get((pooling, domain))})
    return pd.DataFrame(rows)


def _rows(table: Any, domains: list[str], cell: Any, tail: Any = None) -> list[str]:
    out = []
    for (pvr, pooling), grp in table.groupby(["pvr", "pooling"], sort=True):
        cells = {r.domain: cell(r) for r in grp.itertuples()}
        extra = "" if tail is None else " | " + tail(pooling)
        out.append(f"| {pvr} | {METHOD_LABEL.get(pooling, pooling)} | "
                   + " | ".join(cells.get(d, "") for d in domains) + extra + " |")
    return out


def _differences(df: Any, domains: list[str], reps: int, seed: int) -> list[dict[str, Any]]:
    diffs = [paired_difference(df, pvr, d, reps, seed) for pvr in sorted(set(df["pvr"])) for d in domains]
    return [x for x in diffs if x is not None]


def twin_table(world: Any, csv_paths: Sequence[str | os.PathLike], out_md: str | os.PathLike,
               out_csv: str | os.PathLike, reps: int = 2000, seed: int = 0) -> Any:
    """Table II's layout (domains x PVR / PVR+AFA) from a world's rollout CSVs, with the paper's numbers beside,
    each cell's per-seed scores, and the paired difference PVR+AFA - PVR per domain (written atomically)."""
    import pandas as pd

    from afa.sim.tabletop import get_world

    world = get_world(world) if isinstance(world, str) else world
    df = pd.concat([pd.read_csv(require_file(p, f"the `eval` rule of {world.name}")) for p in csv_paths],
                   ignore_index=True)
    table = _cells(world, df, reps, seed)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    domains = [d for d in DOMAIN_ORDER if d in set(table["domain"])]
    diffs = _differences(df, domains, reps, seed)
    reasons = _reasons([(r.n_seeds, r.ci_low, r.ci_high) for r in table.itertuples()]
                       + [(x["n_seeds"], x["ci_low"], x["ci_high"]) for x in diffs])
    why = f"\u2020: {'; '.join(reasons)} (the per-seed scores are in the CSV and below). " if reasons else ""
    lines = [f"{world.caption} The 95% interval is a stratified bootstrap of the rollouts within each training "
             f"seed: it carries the variation between scenes, not between training seeds. {why}{world.paper_note}",
             "", "| PVR | method | " + " | ".join(domains) + " | paper ID | paper OOD |",
             "|---|---|" + "---|" * len(domains) + "---|---|"]

    def paper(pooling: str) -> str:
        return " | ".join("" if (p := world.paper.get((pooling, d))) is None else f"{p:.1f}" for d in ("id", "ood"))

    lines += _rows(table, domains, lambda r: f"{r.score:.1f} [{r.ci_low:.1f}, {r.ci_high:.1f}]"
                   f"{flag(r.n_seeds, r.ci_low, r.ci_high)} (n={r.n_rollouts})", paper)
    lines += ["", "Per training seed (mean score in %, seeds in order):", "",
              "| PVR | method | " + " | ".join(domains) + " |", "|---|---|" + "---|" * len(domains)]
    lines += _rows(table, domains, lambda r: r.per_seed)
    if diffs:
        lines += ["", "Paired difference PVR+AFA - PVR (points; pairs share their scene: same seed and rollout; "
                  "interval: pairs resampled within seeds; p: exact two-sided sign-flip test of the pairs):", "",
                  "| PVR | domain | difference | p | pairs |", "|---|---|---|---|---|"]
        lines += [f"| {x['pvr']} | {x['domain']} | {x['difference']:+.1f} [{x['ci_low']:+.1f}, {x['ci_high']:+.1f}]"
                  f"{flag(x['n_seeds'], x['ci_low'], x['ci_high'])} | {x['p_sign_flip']:.3g} | {x['n_pairs']} |"
                  for x in diffs]
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return table
