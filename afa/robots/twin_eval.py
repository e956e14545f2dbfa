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

__all__ = ["PAPER_TABLE_II", "COLUMNS", "evaluate_twin", "twin_table", "frame_strip"]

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


def twin_table(csv_paths: Sequence[str | os.PathLike], out_md: str | os.PathLike, out_csv: str | os.PathLike,
               reps: int = 2000, seed: int = 0) -> Any:
    """Table II's layout (domains x PVR / PVR+AFA) from the rollout CSVs, with the paper's numbers beside."""
    import pandas as pd

    df = pd.concat([pd.read_csv(require_file(p, "the `twin_eval` rule")) for p in csv_paths], ignore_index=True)
    rows = []
    for (pvr, pooling, domain), grp in df.groupby(["pvr", "pooling", "domain"], sort=True):
        m, lo, hi, n = _cell(grp, reps, seed)
        paper = PAPER_TABLE_II.get((pooling, "ood" if domain != "id" else "id")) if domain in ("id", "ood") else None
        rows.append({"pvr": pvr, "pooling": pooling, "domain": domain, "score": m, "ci_low": lo, "ci_high": hi,
                     "n_rollouts": n, "n_seeds": grp["seed"].nunique(), "lifted": float(grp["lifted"].mean()),
                     "paper": paper})
    table = pd.DataFrame(rows)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    domains = [d for d in ("id", "distractors", "lighting", "ood") if d in set(table["domain"])]
    lines = ["Table II counterpart: closed-loop success on the simulated SO-101 twin (pick 0.5 + place 0.5; mean "
             "score in %, 95% stratified-bootstrap interval over rollouts within seeds; n = seeds x rollouts). "
             "Paper: DINOv3 on the real SO-101, 20 rollouts, one seed.", "",
             "| PVR | method | " + " | ".join(domains) + " | paper ID | paper OOD |",
             "|---|---|" + "---|" * len(domains) + "---|---|"]
    for (pvr, pooling), grp in table.groupby(["pvr", "pooling"], sort=True):
        cells = {r.domain: f"{r.score:.1f} [{r.ci_low:.1f}, {r.ci_high:.1f}] (n={r.n_rollouts})"
                 for r in grp.itertuples()}
        paper = [PAPER_TABLE_II.get((pooling, d)) for d in ("id", "ood")]
        lines.append(f"| {pvr} | {_LABEL.get(pooling, pooling)} | " + " | ".join(cells.get(d, "") for d in domains)
                     + " | " + " | ".join("" if p is None else f"{p:.1f}" for p in paper) + " |")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return table
