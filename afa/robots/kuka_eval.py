"""Closed-loop evaluation on the KUKA pushing twin, and Table II's planar-pushing column.

``evaluate_kuka`` runs each policy checkpoint for ``n_episodes`` episodes per domain through the deploy path
itself, as ``afa.robots.twin_eval.evaluate_twin`` does for the SO-101 twin: ``PolicyRunner`` and ``run_loop``
drive ``afa.robots.kuka_twin.KukaTwin``. Episode ``i`` of the policy trained with seed ``s`` meets the scene
``sample_layout(domain, s, i)`` (every pooling meets the same scenes). Score 1 when the block ends within the
target's position and yaw tolerance (``afa.sim.kuka.on_target``), else 0.

``kuka_table`` writes the pushing column's table (``reports/table_real_world_push.md``): per (PVR, pooling)
and domain the success rate in percent over seeds x episodes with a 95% stratified-bootstrap interval,
beside the paper's Table II (KUKA iiwa 14 planar pushing: ID 80 / 80, OOD 0 / 100 for PVR / PVR+AFA).
"""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from afa.io import atomic_path, require_file

__all__ = ["PAPER_TABLE_II_PUSH", "COLUMNS", "evaluate_kuka", "kuka_table"]

log = logging.getLogger("afa.robots")
#: The paper's Table II, planar-pushing column (success in %): {(pooling, domain): score}.
PAPER_TABLE_II_PUSH = {("global", "id"): 80.0, ("afa", "id"): 80.0, ("global", "ood"): 0.0, ("afa", "ood"): 100.0}
COLUMNS = ("pvr", "pooling", "seed", "domain", "episode", "score", "pos_error", "yaw_error_deg", "steps")
_LABEL = {"global": "PVR", "afa": "PVR+AFA"}


def _episode(runner: Any, domain: str, seed: int, episode: int, max_steps: int, keep_frames: bool,
             size: tuple[int, int]) -> Any:
    from afa.robots.deploy import run_loop
    from afa.robots.kuka_twin import make_kuka_twin

    robot = make_kuka_twin(domain, seed, episode, cameras=runner.cameras, height=size[0], width=size[1])
    robot.keep_frames = keep_frames
    runner.check_robot(robot)
    run_loop(robot, runner, runner.fps, max_steps, clock=lambda: 0.0, sleep=lambda _s: None, echo=log.info)
    return robot


def evaluate_kuka(policy_paths: Sequence[str | os.PathLike], domains: Sequence[str], n_episodes: int,
                  max_steps: int, out_csv: str | os.PathLike, weights_dir: str = "resources/weights",
                  strip_dir: str | os.PathLike | None = None, height: int = 224,
                  width: int = 224) -> list[dict[str, Any]]:
    """Closed-loop episodes of every checkpoint in every domain; one CSV row per episode (written atomically).

    With ``strip_dir``, the first episode of the first checkpoint in each domain is saved as a frame strip
    ``{strip_dir}/{domain}.png`` (top camera, every 6th step).
    """
    from afa.policy import load_policy
    from afa.robots.deploy import PolicyRunner
    from afa.robots.twin_eval import frame_strip

    if n_episodes < 1 or max_steps < 1:
        raise ValueError(f"n_episodes and max_steps must be >= 1, got {n_episodes} and {max_steps}")
    rows = []
    for k, path in enumerate(policy_paths):
        runner = PolicyRunner.load(str(path), weights_dir=weights_dir)
        _, cfg = load_policy(str(path))
        seed = int(cfg.get("seed", 0))
        for domain in domains:
            for e in range(n_episodes):
                strip = strip_dir is not None and k == 0 and e == 0
                res = _episode(runner, domain, seed, e, max_steps, strip, (height, width))
                r = res.result
                rows.append({"pvr": cfg["pvr"], "pooling": cfg["pooling"], "seed": seed, "domain": domain,
                             "episode": e, "score": r["score"], "pos_error": round(r["pos_error"], 5),
                             "yaw_error_deg": round(r["yaw_error_deg"], 3), "steps": r["steps"]})
                log.info("%s", rows[-1])
                if strip:
                    frame_strip(res.frames, Path(strip_dir) / f"{domain}.png",
                                f"{cfg['pooling']} {domain}: score {r['score']}", every=15)
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return rows


def _cell(grp: Any, reps: int, seed: int) -> tuple[float, float, float, int]:
    from afa.core.stats import mean_score, stratified_bootstrap_ci

    mat = grp.pivot_table(index="episode", columns="seed", values="score").dropna().to_numpy() * 100
    lo, hi = stratified_bootstrap_ci(mat, mean_score, reps=reps, seed=seed)
    return float(mat.mean()), lo, hi, int(mat.size)


def kuka_table(csv_paths: Sequence[str | os.PathLike], out_md: str | os.PathLike, out_csv: str | os.PathLike,
               reps: int = 2000, seed: int = 0) -> Any:
    """The pushing column of Table II (domains x PVR / PVR+AFA) from the episode CSVs, the paper's numbers beside."""
    import pandas as pd

    df = pd.concat([pd.read_csv(require_file(p, "the `kuka_eval` rule")) for p in csv_paths], ignore_index=True)
    rows = []
    for (pvr, pooling, domain), grp in df.groupby(["pvr", "pooling", "domain"], sort=True):
        m, lo, hi, n = _cell(grp, reps, seed)
        paper = PAPER_TABLE_II_PUSH.get((pooling, domain))
        rows.append({"pvr": pvr, "pooling": pooling, "domain": domain, "score": m, "ci_low": lo, "ci_high": hi,
                     "n_episodes": n, "n_seeds": grp["seed"].nunique(),
                     "median_pos_error_mm": 1000 * float(grp["pos_error"].median()), "paper": paper})
    table = pd.DataFrame(rows)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    domains = [d for d in ("id", "distractors", "lighting", "ood") if d in set(table["domain"])]
    lines = ["Table II counterpart, planar pushing: closed-loop success on the simulated KUKA LBR iiwa 14 (block "
             "within 2 cm and 10 degrees of the target at the end; success in %, 95% stratified-bootstrap interval "
             "over episodes within seeds; n = seeds x episodes). Paper: the real KUKA, 10 ID / 16 OOD rollouts.", "",
             "| PVR | method | " + " | ".join(domains) + " | paper ID | paper OOD |",
             "|---|---|" + "---|" * len(domains) + "---|---|"]
    for (pvr, pooling), grp in table.groupby(["pvr", "pooling"], sort=True):
        cells = {r.domain: f"{r.score:.1f} [{r.ci_low:.1f}, {r.ci_high:.1f}] (n={r.n_episodes})"
                 for r in grp.itertuples()}
        paper = [PAPER_TABLE_II_PUSH.get((pooling, d)) for d in ("id", "ood")]
        lines.append(f"| {pvr} | {_LABEL.get(pooling, pooling)} | " + " | ".join(cells.get(d, "") for d in domains)
                     + " | " + " | ".join("" if p is None else f"{p:.1f}" for p in paper) + " |")
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return table
