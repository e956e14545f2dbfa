"""Closed-loop evaluation on the SO-101 twin and the counterpart of the paper's Table II.

``evaluate_twin`` runs each policy checkpoint for ``n_rollouts`` rollouts per domain through the deploy
path itself: ``afa.robots.deploy.PolicyRunner`` (camera frame -> PVR -> pooling -> policy -> limits) and
``run_loop`` drive ``afa.robots.twin.SO101Twin`` as they drive a real follower. Rollout ``i`` of the policy
trained with seed ``s`` meets the scene ``sample_layout(domain, s, i)`` (every pooling meets the same
scenes). Scores follow the paper: 0 / 0.5 (box lifted) / 1 (box in the can), at the end of ``max_steps``.

``twin_table`` writes ``reports/table_real_world.md``: per (PVR, pooling) and domain the mean score in
percent over seeds x rollouts, with a 95% stratified-bootstrap interval (rollouts resampled within each
seed), beside the paper's Table II (DINOv3 on the real SO-101: ID 87.5 / 85.0, OOD 17.5 / 75.0 for PVR /
PVR+AFA; 20 rollouts each, one seed).
"""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from afa.io import atomic_path, require_file

__all__ = ["PAPER_TABLE_II", "COLUMNS", "evaluate_twin", "twin_table", "paired_difference", "frame_strip"]

log = logging.getLogger("afa.robots")
#: The paper's Table II (success in %, SO-101 pick and place, DINOv3): {(pooling, domain): score}.
PAPER_TABLE_II = {("global", "id"): 87.5, ("afa", "id"): 85.0, ("global", "ood"): 17.5, ("afa", "ood"): 75.0}
COLUMNS = ("pvr", "pooling", "seed", "domain", "rollout", "score", "lifted", "placed", "steps")
_LABEL = {"global": "PVR", "afa": "PVR+AFA"}


def _rollout(runner: Any, domain: str, seed: int, rollout: int, max_steps: int, keep_frames: bool,
             size: tuple[int, int]) -> Any:
    from afa.robots.deploy import run_loop
    from afa.robots.twin import make_twin

    robot = make_twin(domain, seed, rollout, cameras=runner.cameras, height=size[0], width=size[1])
    robot.keep_frames = keep_frames
    runner.check_robot(robot)
    run_loop(robot, runner, runner.fps, max_steps, clock=lambda: 0.0, sleep=lambda _s: None, echo=log.info)
    return robot


def evaluate_twin(policy_paths: Sequence[str | os.PathLike], domains: Sequence[str], n_rollouts: int,
                  max_steps: int, out_csv: str | os.PathLike, weights_dir: str = "resources/weights",
                  strip_dir: str | os.PathLike | None = None, height: int = 224,
                  width: int = 224) -> list[dict[str, Any]]:
    """Closed-loop rollouts of every checkpoint in every domain; one CSV row per rollout (written atomically).

    With ``strip_dir``, the first rollout of the first checkpoint in each domain is saved as a frame strip
    ``{strip_dir}/{domain}.png`` (top camera, every 6th step). ``height``/``width``: the cameras' size, that of
    the recorded demonstrations.
    """
    from afa.robots.deploy import PolicyRunner

    if n_rollouts < 1 or max_steps < 1:
        raise ValueError(f"n_rollouts and max_steps must be >= 1, got {n_rollouts} and {max_steps}")
    rows = []
    for k, path in enumerate(policy_paths):
        runner = PolicyRunner.load(str(path), weights_dir=weights_dir)
        from afa.policy import load_policy

        _, cfg = load_policy(str(path))
        seed = int(cfg.get("seed", 0))
        for domain in domains:
            for r in range(n_rollouts):
                strip = strip_dir is not None and k == 0 and r == 0
                robot = _rollout(runner, domain, seed, r, max_steps, strip, (height, width))
                res = robot.result
                rows.append({"pvr": cfg["pvr"], "pooling": cfg["pooling"], "seed": seed, "domain": domain,
                             "rollout": r, "score": res["score"], "lifted": int(res["lifted"]),
                             "placed": int(res["placed"]), "steps": res["steps"]})
                log.info("%s", rows[-1])
                if strip:
                    frame_strip(robot.frames, Path(strip_dir) / f"{domain}.png", f"{cfg['pooling']} {domain}: "
                                f"score {res['score']}")
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return rows


def frame_strip(frames: Sequence[np.ndarray], out_png: str | os.PathLike, title: str = "", every: int = 6) -> None:
    """Every ``every``-th frame (and the last) side by side in one PNG."""
    from PIL import Image, ImageDraw

    if not frames:
        raise ValueError("frame_strip: no frames")
    idx = sorted(set(range(0, len(frames), every)) | {len(frames) - 1})
    strip = np.concatenate([np.asarray(frames[i]) for i in idx], axis=1)
    img = Image.fromarray(strip)
    if title:
        ImageDraw.Draw(img).text((4, 4), title, fill=(255, 255, 255))
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out_png) as tmp:
        img.save(tmp, format="PNG")


def _cell(grp: Any, reps: int, seed: int) -> tuple[float, float, float, int]:
    from afa.core.stats import mean_score, stratified_bootstrap_ci

    mat = grp.pivot_table(index="rollout", columns="seed", values="score").dropna().to_numpy() * 100
    lo, hi = stratified_bootstrap_ci(mat, mean_score, reps=reps, seed=seed)
    return float(mat.mean()), lo, hi, int(mat.size)


def _flag(n_seeds: int, lo: float, hi: float) -> str:
    from afa.core.stats import interval_flag

    return "\u2020" if interval_flag(n_seeds, lo, hi) else ""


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
                         f"unpaired: {missing}; re-run twin_eval for both")
    diff = (sides[a] - sides[b].reindex(sides[a].index)).rename("d").reset_index()
    mat = diff.pivot_table(index="rollout", columns="seed", values="d").to_numpy() * 100
    lo, hi = stratified_bootstrap_ci(mat, mean_score, reps=reps, seed=seed)
    return {"pvr": pvr, "domain": domain, "difference": float(mat.mean()), "ci_low": lo, "ci_high": hi,
            "p_sign_flip": sign_flip_pvalue(diff["d"].to_numpy()), "n_pairs": int(mat.size),
            "n_seeds": int(diff["seed"].nunique())}


def twin_table(csv_paths: Sequence[str | os.PathLike], out_md: str | os.PathLike, out_csv: str | os.PathLike,
               reps: int = 2000, seed: int = 0) -> Any:
    """Table II's layout (domains x PVR / PVR+AFA) from the rollout CSVs, with the paper's numbers beside,
    each cell's per-seed scores, and the paired difference PVR+AFA - PVR per domain."""
    import pandas as pd

    df = pd.concat([pd.read_csv(require_file(p, "the `twin_eval` rule")) for p in csv_paths], ignore_index=True)
    rows = []
    for (pvr, pooling, domain), grp in df.groupby(["pvr", "pooling", "domain"], sort=True):
        m, lo, hi, n = _cell(grp, reps, seed)
        paper = PAPER_TABLE_II.get((pooling, "ood" if domain != "id" else "id")) if domain in ("id", "ood") else None
        per_seed = grp.groupby("seed")["score"].mean() * 100
        rows.append({"pvr": pvr, "pooling": pooling, "domain": domain, "score": m, "ci_low": lo, "ci_high": hi,
                     "n_rollouts": n, "n_seeds": grp["seed"].nunique(), "lifted": float(grp["lifted"].mean()),
                     "success": float((grp["score"] == 1.0).mean() * 100),
                     "per_seed": " / ".join(f"{v:.1f}" for v in per_seed), "paper": paper})
    table = pd.DataFrame(rows)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    domains = [d for d in ("id", "distractors", "lighting", "ood") if d in set(table["domain"])]
    n_seeds = int(table["n_seeds"].max())
    lines = ["Table II counterpart: closed-loop success on the simulated SO-101 twin (pick 0.5 + place 0.5; mean "
             "score in %; n = seeds x rollouts). The 95% interval is a stratified bootstrap of the rollouts within "
             "each training seed: it carries the variation between scenes, not between training seeds. "
             f"\u2020: {n_seeds} training seed{'s' if n_seeds != 1 else ''}, too few for an interval over seeds "
             "(the per-seed scores are in the CSV and below). Paper: DINOv3 on the real SO-101, 20 rollouts, "
             "one seed.", "",
             "| PVR | method | " + " | ".join(domains) + " | paper ID | paper OOD |",
             "|---|---|" + "---|" * len(domains) + "---|---|"]
    for (pvr, pooling), grp in table.groupby(["pvr", "pooling"], sort=True):
        cells = {r.domain: f"{r.score:.1f} [{r.ci_low:.1f}, {r.ci_high:.1f}]{_flag(r.n_seeds, r.ci_low, r.ci_high)} "
                           f"(n={r.n_rollouts})" for r in grp.itertuples()}
        paper = [PAPER_TABLE_II.get((pooling, d)) for d in ("id", "ood")]
        lines.append(f"| {pvr} | {_LABEL.get(pooling, pooling)} | " + " | ".join(cells.get(d, "") for d in domains)
                     + " | " + " | ".join("" if p is None else f"{p:.1f}" for p in paper) + " |")
    lines += ["", "Per training seed (mean score in %, seeds in order):", "",
              "| PVR | method | " + " | ".join(domains) + " |", "|---|---|" + "---|" * len(domains)]
    for (pvr, pooling), grp in table.groupby(["pvr", "pooling"], sort=True):
        cells = {r.domain: r.per_seed for r in grp.itertuples()}
        lines.append(f"| {pvr} | {_LABEL.get(pooling, pooling)} | " + " | ".join(cells.get(d, "") for d in domains)
                     + " |")
    diffs = [paired_difference(df, pvr, d, reps, seed) for pvr in sorted(set(df["pvr"])) for d in domains]
    diffs = [x for x in diffs if x is not None]
    if diffs:
        lines += ["", "Paired difference PVR+AFA - PVR (points; pairs share their scene: same seed and rollout; "
                  "interval: pairs resampled within seeds; p: exact two-sided sign-flip test of the pairs):", "",
                  "| PVR | domain | difference | p | pairs |", "|---|---|---|---|---|"]
        for x in diffs:
            lines.append(f"| {x['pvr']} | {x['domain']} | {x['difference']:+.1f} [{x['ci_low']:+.1f}, "
                         f"{x['ci_high']:+.1f}]{_flag(x['n_seeds'], x['ci_low'], x['ci_high'])} | "
                         f"{x['p_sign_flip']:.3g} | {x['n_pairs']} |")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return table
