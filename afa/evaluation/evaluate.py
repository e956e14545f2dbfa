"""Stage ``evaluate``: closed-loop rollouts of trained policies in the in-domain and perturbed scenes.

One job evaluates every seed's policy of a (PVR, pooling, task) with the PVR built once. Rollout ``i`` of
domain ``d`` of the seed-``s`` policy uses the evaluation layout ``(task, "eval", eval_layout_index(s, i))``
and the scene of ``(d, s, i)``, so every pooling and PVR of one seed meets the same scenes. ``n_envs`` environments step in lockstep (:class:`afa.evaluation.lockstep.SlotScheduler`): each
step renders the active environments, encodes their frames (on a GPU one batched PVR and policy forward;
on the CPU one forward per environment, whose rounding then does not depend on who shares the step) and
steps each environment; an environment whose rollout ends (success, ``max_steps``
or an error) picks up the next pending rollout.

Determinism: the actions of a rollout are sampled from a generator seeded by (seed, domain, rollout)
alone, layouts and scenes are pure functions of the rollout and, on the CPU, each frame is encoded alone, so
results do not depend on ``n_envs`` or on the order in which rollouts are scheduled.

Outputs: ``rollouts.csv`` (:mod:`afa.io.rollouts`) and a PNG strip with a few frames of the first rollout
of each domain.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from afa.core.config import EvalConfig
from afa.evaluation.lockstep import RolloutResult, run_rollouts
from afa.io import rollouts as rollouts_file
from afa.io.common import atomic_path, rebuild_hint

__all__ = ["EvalConfig", "RolloutResult", "evaluate_policy", "run_rollouts", "check_policy_config"]

log = logging.getLogger(__name__)


def check_policy_config(config: dict[str, Any], pvr: Any, env_cfg: Any, policy_path: Path) -> None:
    """Refuse a checkpoint trained on another PVR, task, camera or image size than this evaluation's.

    The camera and image size come from the feature cache's attributes recorded in the checkpoint.

    Raises:
        ValueError: naming the mismatch and the rule that makes the right file.
    """
    from afa.policy import check_features_match

    problems = []
    if config.get("pvr") != pvr.name:
        problems.append(f"it was trained on features of PVR {config.get('pvr')!r}, not {pvr.name!r}")
    else:
        try:
            check_features_match(config, pvr.name, pvr.embed_dim, pvr.grid, random_init=pvr.random_init,
                                 weights_sha256=pvr.weights_sha256)  # fmt: skip
        except ValueError as exc:
            problems.append(str(exc))
    if "task" in config and config["task"] != env_cfg.task:
        problems.append(f"it was trained on task {config['task']!r}, not {env_cfg.task!r}")
    feats = config.get("features_attrs") or {}
    for key in ("camera", "image_size"):
        got, want = feats.get(key), getattr(env_cfg, key)
        if got in (None, "", 0):
            problems.append(f"its feature cache did not record the {key} of its demonstrations (an older file)")
        elif got != want:
            problems.append(f"its demonstrations were rendered with {key}={got!r}, this evaluation uses {want!r}")
    if problems:
        raise ValueError(f"policy {policy_path} does not match this evaluation: " + "; ".join(problems)
                         + f". Rebuild it: {rebuild_hint(policy_path, 'train')}.")  # fmt: skip


def _write_frames_png(path: Path, results: Sequence[RolloutResult], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    firsts = [r for r in results if r.rollout == 0 and r.frames] or [r for r in results if r.rollout == 0]
    n_rows, n_cols = max(1, len(firsts)), max([len(r.frames) for r in firsts] + [1])
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(1.6 * n_cols, 1.75 * n_rows + 0.3), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for row, r in enumerate(firsts):
        for col, (step, img) in enumerate(r.frames):
            axes[row, col].imshow(img, interpolation="nearest")
            axes[row, col].set_title(f"step {step}", fontsize=7, pad=2)
        outcome = "success" if r.success else ("error" if r.error else "fail")
        axes[row, 0].text(-0.08, 0.5, f"{r.domain}\n({outcome}, {r.steps} steps)", transform=axes[row, 0].transAxes,
                          rotation=90, ha="right", va="center", fontsize=7)  # fmt: skip
    fig.suptitle(title, fontsize=8)
    fig.tight_layout(rect=(0.03, 0, 1, 0.95))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)


def _check_failures(results: Sequence[RolloutResult], cfg: EvalConfig) -> None:
    failed = [r for r in results if r.error]
    for r in failed:
        log.warning("rollout %s/%d failed: %s", r.domain, r.rollout, r.error)
    if len(failed) > math.floor(cfg.max_failed_fraction * len(results) + 1e-9):
        raise RuntimeError(f"{len(failed)} of {len(results)} rollouts raised in the simulator (more than "
                           f"max_failed_fraction={cfg.max_failed_fraction}); first error: {failed[0].error}")  # fmt: skip


def evaluate_policy(
    policy_path: str | Path,
    pvr: Any,
    env_cfg: Any,
    cfg: EvalConfig,
    out_csv: str | Path,
    out_frames_png: str | Path,
    progress: bool = True,
    *,
    env_factory: Callable[[Any], Any] | None = None,
) -> list[dict[str, Any]]:
    """Evaluate one trained policy in every domain of ``cfg``; write ``rollouts.csv`` and a frames strip.

    Args:
        policy_path: ``results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt``.
        pvr: the frozen PVR the policy was trained on, built with ``afa.pvr.create_pvr`` (once per job).
        env_cfg: ``afa.sim.metaworld.EnvConfig`` (task, camera, image size, rendering quality).
        cfg: ``EvalConfig``.
        out_csv: destination of the rollout table (:data:`afa.io.rollouts.COLUMNS`).
        out_frames_png: destination of the frames strip.
        progress: show a tqdm bar.
        env_factory: see :func:`afa.evaluation.lockstep.run_rollouts` (fault-injection tests only).

    Returns:
        The rows written to ``out_csv``.

    Raises:
        FileNotFoundError / ArtifactError: the policy file is missing or broken (names the rule that makes it).
        ValueError: the policy was trained under another PVR/task/camera/image size.
        RuntimeError: more than ``cfg.max_failed_fraction`` of the rollouts raised in the simulator
            (nothing is written then).
    """
    from afa.policy import load_policy

    policy_path = Path(policy_path)
    device = cfg.resolved_device()
    policy, pconfig = load_policy(policy_path)
    pvr = pvr.to(device)
    check_policy_config(pconfig, pvr, env_cfg, policy_path)
    policy = policy.to(device).eval()
    seed = int(pconfig.get("seed", 0))
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    results = run_rollouts(policy, pvr, env_cfg, cfg, seed=seed, device=device, progress=progress, timings=timings,
                           env_factory=env_factory)  # fmt: skip
    wall, n_steps = time.perf_counter() - t0, sum(r.steps for r in results)
    log.info("%s: %d rollouts, %d env-steps in %.1f s (%.1f steps/s); seconds per component: %s", policy_path,
             len(results), n_steps, wall, n_steps / max(wall, 1e-9), json.dumps({k: round(v, 2) for k, v in timings.items()}))  # fmt: skip
    _check_failures(results, cfg)
    pooling = pconfig.get("pooling", "")
    rows = [
        {"pvr": pvr.name, "pooling": pooling, "task": env_cfg.task, "seed": seed, "domain": r.domain,
         "rollout": r.rollout, "success": int(r.success), "steps": r.steps, "error": r.error,
         "scene": json.dumps(r.scene, sort_keys=True), "random_init": int(bool(pvr.random_init))}
        for r in results
    ]  # fmt: skip
    rollouts_file.write_rollouts(out_csv, rows)
    _write_frames_png(Path(out_frames_png), results, f"{pvr.name} + {pooling}, {env_cfg.task}, seed {seed} "
                                                     "(rollout 0 of each domain)")  # fmt: skip
    return rows
