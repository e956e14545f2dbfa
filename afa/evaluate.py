"""Stage: closed-loop evaluation of one policy in the in-domain and perturbed scenes.

One job = one (PVR, pooling, task, seed). Rollout ``i`` of domain ``d`` always uses the evaluation layout
``(task, "eval", i)`` and the scene ``sample_scene(d, task, seed, i)``, so every policy meets the same scenes. ``n_envs``
environments step in lockstep in one process: each step renders the active environments, encodes their
frames with ONE batched PVR forward, runs the policy once on the batch and steps each environment. An
environment whose rollout ends (success, ``max_steps`` or an error) picks up the next pending rollout.

Determinism: the actions of a rollout are sampled from a generator seeded by (seed, domain, rollout)
alone, and layouts and scenes are pure functions of the rollout index, so results do not depend on
``n_envs`` or on the order in which rollouts are scheduled.

Outputs: ``rollouts.csv`` (one row per rollout, ``ROLLOUT_COLUMNS``) and a PNG strip with a few frames of
the first rollout of each domain.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from afa.io import atomic_path, require_file
from afa.utils import resolve_device, stable_hash

__all__ = [
    "EvalConfig",
    "RolloutResult",
    "ROLLOUT_COLUMNS",
    "evaluate_policy",
    "run_rollouts",
    "check_policy_config",
    "eval_config_from_dict",
]

log = logging.getLogger(__name__)

ROLLOUT_COLUMNS: tuple[str, ...] = (
    "pvr",
    "pooling",
    "task",
    "seed",
    "domain",
    "rollout",
    "success",
    "steps",
    "error",
    "scene",
    "random_init",
)

#: MetaWorld raises once an episode passes ``max_path_length`` steps.
METAWORLD_MAX_PATH_LENGTH = 500


def _domains() -> tuple[str, ...]:
    from afa.envs.perturb import DOMAINS

    return tuple(DOMAINS)


@dataclass(frozen=True)
class EvalConfig:
    """How a policy is evaluated.

    Args:
        domains: evaluation domains, a subset of ``afa.envs.perturb.DOMAINS`` (``id``, ``lighting``,
            ``texture``).
        n_rollouts: rollouts per domain (rollout i uses eval layout i and scene i of the domain).
        max_steps: step budget per rollout (MetaWorld allows at most 500).
        n_envs: environments stepped in lockstep (one batched PVR forward per step).
        deterministic: act with the policy's mean instead of sampling.
        max_failed_fraction: the job fails if more than this fraction of rollouts raise in the simulator.
        device: ``cpu``, ``cuda``, ``cuda:N`` or ``auto`` (CUDA when available) for the PVR and policy.
    """

    domains: tuple[str, ...] = ("id", "lighting", "texture")
    n_rollouts: int = 4
    max_steps: int = 175
    n_envs: int = 4
    deterministic: bool = False
    max_failed_fraction: float = 0.1
    device: str = "cpu"

    def __post_init__(self) -> None:
        domains = tuple(self.domains) if not isinstance(self.domains, str) else (self.domains,)
        object.__setattr__(self, "domains", domains)
        valid = _domains()
        bad = [d for d in domains if d not in valid]
        if not domains or bad:
            raise ValueError(f"domains must be a non-empty subset of {list(valid)}, got {list(domains)}")
        if len(set(domains)) != len(domains):
            raise ValueError(f"domains must not repeat, got {list(domains)}")
        for name in ("n_rollouts", "max_steps", "n_envs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        if self.max_steps > METAWORLD_MAX_PATH_LENGTH:
            raise ValueError(f"max_steps must be <= {METAWORLD_MAX_PATH_LENGTH} (MetaWorld's limit), got {self.max_steps}")
        if not isinstance(self.deterministic, bool):
            raise ValueError(f"deterministic must be a bool, got {self.deterministic!r}")
        if not 0.0 <= float(self.max_failed_fraction) <= 1.0:
            raise ValueError(f"max_failed_fraction must be in [0, 1], got {self.max_failed_fraction!r}")
        if not (self.device in ("cpu", "cuda", "auto") or str(self.device).startswith("cuda:")):
            raise ValueError(f"device must be 'cpu', 'cuda', 'cuda:N' or 'auto', got {self.device!r}")

    def resolved_device(self) -> str:
        return resolve_device(self.device)


@dataclass
class RolloutResult:
    """The outcome of one rollout (``final_proprio`` is kept for determinism checks, not written)."""

    domain: str
    rollout: int
    success: bool = False
    steps: int = 0
    error: str = ""
    scene: dict[str, Any] = field(default_factory=dict)
    final_proprio: np.ndarray | None = None
    frames: list[tuple[int, np.ndarray]] = field(default_factory=list)


# --------------------------------------------------------------------------------------------------
# checkpoint / PVR consistency
# --------------------------------------------------------------------------------------------------
def _policy_rule_hint(pvr: str, config: dict[str, Any], policy_path: Path) -> str:
    pooling = config.get("pooling", "{pooling}")
    task = config.get("task", "{task}")
    seed = config.get("seed", "{seed}")
    return f"`snakemake results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt` (rule train)"


def _find_key(d: Any, key: str) -> Any:
    """First value stored under ``key`` anywhere in a nested dict (JSON strings are opened)."""
    if isinstance(d, str):
        try:
            d = json.loads(d)
        except (ValueError, TypeError):
            return None
    if isinstance(d, dict):
        if key in d:
            return d[key]
        for v in d.values():
            found = _find_key(v, key)
            if found is not None:
                return found
    return None


def check_policy_config(config: dict[str, Any], pvr: Any, env_cfg: Any, policy_path: Path) -> None:
    """Refuse a checkpoint trained on another PVR, task, camera or image size than this evaluation's.

    Raises:
        ValueError: naming the mismatch and the rule that makes the right file.
    """
    from afa.policy import check_features_match

    problems = []
    if config.get("pvr") != pvr.name:
        problems.append(f"it was trained on features of PVR {config.get('pvr')!r}, not {pvr.name!r}")
    else:
        try:
            check_features_match(
                config, pvr.name, pvr.embed_dim, pvr.grid, random_init=pvr.random_init,
                weights_sha256=pvr.weights_sha256,
            )
        except ValueError as exc:
            problems.append(str(exc))
    if "task" in config and config["task"] != env_cfg.task:
        problems.append(f"it was trained on task {config['task']!r}, not {env_cfg.task!r}")
    feats = dict(config.get("features_attrs") or {})
    demos = config.get("demos_path")
    if demos and Path(demos).is_file():  # best effort: the feature cache keeps only a hash of the demos' attrs
        try:
            import h5py

            with h5py.File(demos, "r") as f:
                feats.update({k: f.attrs[k] for k in ("camera", "image_size") if k in f.attrs})
        except (OSError, ImportError) as exc:
            log.debug("could not read %s for the camera/image-size check: %s", demos, exc)
    for key in ("camera", "image_size"):
        got = _find_key(feats, key)
        if hasattr(got, "item"):
            got = got.item()
        if isinstance(got, bytes):
            got = got.decode()
        want = getattr(env_cfg, key)
        if got is not None and got != want:
            problems.append(f"its demonstrations were rendered with {key}={got!r}, this evaluation uses {want!r}")
    if problems:
        raise ValueError(
            f"policy {policy_path} does not match this evaluation: "
            + "; ".join(problems)
            + f". Rebuild it with {_policy_rule_hint(pvr.name, config, policy_path)}."
        )


# --------------------------------------------------------------------------------------------------
# action sampling
# --------------------------------------------------------------------------------------------------
def _action_generator(seed: int, domain: str, rollout: int):
    """CPU torch generator of the actions of one rollout: a function of (seed, domain, rollout) only."""
    import torch

    return torch.Generator().manual_seed(stable_hash("eval-actions", int(seed), domain, int(rollout)))


def _policy_std(policy: Any) -> float:
    std = getattr(policy, "action_std", 0.1)
    if hasattr(std, "item"):
        std = std.item()
    return float(std)


# --------------------------------------------------------------------------------------------------
# the lockstep loop
# --------------------------------------------------------------------------------------------------
@dataclass
class _Slot:
    env: Any
    job: tuple[str, int] | None = None
    result: RolloutResult | None = None
    rng: Any = None  # torch.Generator of this rollout
    image: np.ndarray | None = None
    proprio: np.ndarray | None = None
    steps: int = 0


def _frame_steps(max_steps: int, n: int = 5) -> set[int]:
    """Steps at which the frames strip keeps a frame: n evenly spaced from 0 to max_steps (plus the last)."""
    return {int(round(k * max_steps / (n - 1))) for k in range(n)}


def run_rollouts(
    policy: Any,
    pvr: Any,
    env_cfg: Any,
    cfg: EvalConfig,
    seed: int,
    device: str = "cpu",
    progress: bool = True,
    timings: dict[str, float] | None = None,
    keep_frames: bool = True,
    env_factory: Callable[[Any], Any] | None = None,
) -> list[RolloutResult]:
    """Run every (domain, rollout) of ``cfg`` with ``n_envs`` environments in lockstep.

    Args:
        policy: an ``afa.policy.Policy`` in eval mode on ``device``.
        pvr: an ``afa.pvr.PVR`` on ``device``.
        env_cfg: ``afa.envs.EnvConfig`` of the task.
        cfg: evaluation config.
        seed: the policy's training seed (seeds the action sampling with the domain and rollout index).
        timings: if given, seconds spent per component are added to it: ``reset`` (layout, scene,
            first render), ``env_step`` (physics + render), ``pvr``, ``policy``, ``sample``.
        keep_frames: keep a few frames of rollout 0 of each domain (for the report's strip).
        env_factory: builds one environment from ``env_cfg`` (default ``afa.envs.VisuomotorEnv``; tests
            pass a subclass that injects simulator faults).

    Returns:
        One ``RolloutResult`` per rollout, ordered by (domain as in ``cfg.domains``, rollout).
    """
    import torch

    from afa.envs import VisuomotorEnv
    from afa.envs.perturb import sample_scene
    from afa.policy import truncated_normal

    t = timings if timings is not None else {}
    for k in ("reset", "env_step", "pvr", "policy", "sample"):
        t.setdefault(k, 0.0)

    jobs = [(d, i) for d in cfg.domains for i in range(cfg.n_rollouts)]
    pending = list(reversed(jobs))  # pop() from the end keeps the natural order
    results: dict[tuple[str, int], RolloutResult] = {}
    n_envs = min(cfg.n_envs, len(jobs))
    size = env_cfg.image_size
    frame_at = _frame_steps(cfg.max_steps)
    std = _policy_std(policy)
    uses_tokens = getattr(getattr(policy, "pooling", None), "uses_tokens", True)

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), desc=f"eval {pvr.name}/{env_cfg.task} seed{seed}", unit="rollout", leave=False)

    images = np.empty((n_envs, size, size, 3), dtype=np.uint8)  # reused every step
    proprio = np.empty((n_envs, 4), dtype=np.float32)

    def finish(slot: _Slot) -> None:
        assert slot.result is not None
        slot.result.steps = slot.steps
        if slot.proprio is not None:
            slot.result.final_proprio = slot.proprio.copy()
        results[slot.job] = slot.result  # type: ignore[index]
        slot.job = slot.result = slot.rng = None
        if bar is not None:
            bar.update(1)

    def start(slot: _Slot) -> None:
        """Give ``slot`` the next pending rollout that resets cleanly (failed resets are recorded)."""
        while pending:
            domain, i = pending.pop()
            scene = sample_scene(domain, env_cfg.task, seed, i)
            slot.job = (domain, i)
            slot.result = RolloutResult(domain=domain, rollout=i, scene=scene.to_dict())
            slot.rng = _action_generator(seed, domain, i)
            slot.steps = 0
            t0 = time.perf_counter()
            try:
                slot.env.apply_scene(scene)
                obs = slot.env.reset("eval", i)
            except Exception as exc:  # noqa: BLE001 - a simulator fault is a failed rollout, not a crash
                slot.result.error = f"{type(exc).__name__}: {exc}"
                slot.image = slot.proprio = None
                finish(slot)
                continue
            finally:
                t["reset"] += time.perf_counter() - t0
            slot.image, slot.proprio = obs.image, obs.proprio
            if keep_frames and i == 0 and 0 in frame_at:
                slot.result.frames.append((0, obs.image.copy()))
            return

    envs = []
    try:
        for _ in range(n_envs):
            envs.append((env_factory or VisuomotorEnv)(env_cfg))
        slots = [_Slot(env=e) for e in envs]
        for s in slots:
            start(s)
        with torch.inference_mode():
            while True:
                active = [s for s in slots if s.job is not None]
                if not active:
                    break
                b = len(active)
                for k, s in enumerate(active):
                    images[k] = s.image
                    proprio[k] = s.proprio
                t0 = time.perf_counter()
                out = pvr.encode(torch.from_numpy(images[:b]).to(device))
                tokens = out.tokens.half().float() if uses_tokens else out.tokens  # as in the fp16 cache
                if device != "cpu":
                    torch.cuda.synchronize()
                t1 = time.perf_counter()
                mean = policy(tokens, out.global_feat.float(), torch.from_numpy(proprio[:b]).to(device))
                mean = mean.float().cpu()
                t2 = time.perf_counter()
                if cfg.deterministic:
                    actions = mean.numpy()
                else:  # one generator per rollout: the draws do not depend on who shares the batch
                    actions = torch.cat(
                        [truncated_normal(mean[k : k + 1], std, generator=s.rng) for k, s in enumerate(active)]
                    ).numpy()
                t3 = time.perf_counter()
                t["pvr"] += t1 - t0
                t["policy"] += t2 - t1
                t["sample"] += t3 - t2
                finite = np.isfinite(actions).all(axis=1)
                for k, s in enumerate(active):
                    t0 = time.perf_counter()
                    try:
                        if not finite[k]:  # MuJoCo would silently reset on a NaN control: make it loud
                            raise FloatingPointError(f"non-finite action from the policy: {actions[k].tolist()}")
                        obs, success = s.env.step(actions[k])
                    except Exception as exc:  # noqa: BLE001 - recorded, the job decides on the fraction
                        t["env_step"] += time.perf_counter() - t0
                        s.result.error = f"{type(exc).__name__}: {exc}"
                        s.steps += 1
                        finish(s)
                        start(s)
                        continue
                    t["env_step"] += time.perf_counter() - t0
                    s.steps += 1
                    s.image, s.proprio = obs.image, obs.proprio
                    done = bool(success) or s.steps >= cfg.max_steps
                    if keep_frames and s.job[1] == 0 and (s.steps in frame_at or done):
                        s.result.frames.append((s.steps, obs.image.copy()))
                    if success:
                        s.result.success = True
                    if done:
                        finish(s)
                        start(s)
    finally:
        for e in envs:
            try:
                e.close()
            except Exception:  # noqa: BLE001 - closing must not hide the real error
                log.exception("closing an environment failed")
        if bar is not None:
            bar.close()
    return [results[j] for j in jobs]


# --------------------------------------------------------------------------------------------------
# outputs
# --------------------------------------------------------------------------------------------------
def _write_rollouts_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(ROLLOUT_COLUMNS))
        w.writeheader()
        for r in rows:
            w.writerow(r)


def _write_frames_png(path: Path, results: Sequence[RolloutResult], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    firsts = [r for r in results if r.rollout == 0 and r.frames]
    if not firsts:
        firsts = [r for r in results if r.rollout == 0]
    n_rows = max(1, len(firsts))
    n_cols = max([len(r.frames) for r in firsts] + [1])
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(1.6 * n_cols, 1.75 * n_rows + 0.3), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for row, r in enumerate(firsts):
        for col, (step, img) in enumerate(r.frames):
            ax = axes[row, col]
            ax.imshow(img, interpolation="nearest")
            ax.set_title(f"step {step}", fontsize=7, pad=2)
        outcome = "success" if r.success else ("error" if r.error else "fail")
        axes[row, 0].text(
            -0.08, 0.5, f"{r.domain}\n({outcome}, {r.steps} steps)", transform=axes[row, 0].transAxes,
            rotation=90, ha="right", va="center", fontsize=7,
        )
    fig.suptitle(title, fontsize=8)
    fig.tight_layout(rect=(0.03, 0, 1, 0.95))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)


def evaluate_policy(
    policy_path: str | Path,
    pvr_name: Any,
    env_cfg: Any,
    cfg: EvalConfig,
    out_csv: str | Path,
    out_frames_png: str | Path,
    weights_dir: str | Path = "resources/weights",
    progress: bool = True,
    *,
    env_factory: Callable[[Any], Any] | None = None,
) -> list[dict[str, Any]]:
    """Evaluate one trained policy in every domain of ``cfg``; write ``rollouts.csv`` and a frames strip.

    Args:
        policy_path: ``results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt``.
        pvr_name: registry key of the frozen PVR the policy was trained on, or a PVR already built
            with ``afa.pvr.create_pvr`` (a job evaluating several policies builds it once).
        env_cfg: ``afa.envs.EnvConfig`` (task, camera, image size, rendering quality).
        cfg: ``EvalConfig``.
        out_csv: destination of the rollout table (columns ``ROLLOUT_COLUMNS``).
        out_frames_png: destination of the frames strip.
        weights_dir: where the PVR's weight files live.
        progress: show a tqdm bar.
        env_factory: see ``run_rollouts`` (fault-injection tests only).

    Returns:
        The rows written to ``out_csv``.

    Raises:
        FileNotFoundError: the policy file is missing (names the rule that makes it).
        ValueError: the policy was trained under another PVR/task/camera/image size.
        RuntimeError: more than ``cfg.max_failed_fraction`` of the rollouts raised in the simulator
            (nothing is written then).
    """
    from afa.policy import load_policy
    from afa.pvr import create_pvr

    policy_path = Path(policy_path)
    require_file(policy_path, f"`snakemake {policy_path}` (rule train)")
    policy, pconfig = load_policy(policy_path)
    device = cfg.resolved_device()
    t0 = time.perf_counter()
    if isinstance(pvr_name, str):
        pvr = create_pvr(pvr_name, weights_dir=str(weights_dir), device=device)
    else:
        pvr, pvr_name = pvr_name.to(device), pvr_name.name
    check_policy_config(pconfig, pvr, env_cfg, policy_path)
    policy = policy.to(device).eval()
    seed = int(pconfig.get("seed", 0))
    log.info("PVR %s created in %.1f s; evaluating %s", pvr_name, time.perf_counter() - t0, policy_path)

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    results = run_rollouts(
        policy, pvr, env_cfg, cfg, seed=seed, device=device, progress=progress, timings=timings,
        env_factory=env_factory,
    )
    wall = time.perf_counter() - t0
    n_steps = sum(r.steps for r in results)
    log.info(
        "%d rollouts, %d env-steps in %.1f s (%.1f steps/s); seconds per component: %s",
        len(results), n_steps, wall, n_steps / max(wall, 1e-9), json.dumps({k: round(v, 2) for k, v in timings.items()}),
    )

    n_failed = sum(1 for r in results if r.error)
    if n_failed:
        for r in results:
            if r.error:
                log.warning("rollout %s/%d failed: %s", r.domain, r.rollout, r.error)
    if n_failed > math.floor(cfg.max_failed_fraction * len(results) + 1e-9):
        raise RuntimeError(
            f"{n_failed} of {len(results)} rollouts raised in the simulator (more than max_failed_fraction="
            f"{cfg.max_failed_fraction}); first error: {next(r.error for r in results if r.error)}"
        )

    pooling = pconfig.get("pooling", "")
    rows = [
        {
            "pvr": pvr_name,
            "pooling": pooling,
            "task": env_cfg.task,
            "seed": seed,
            "domain": r.domain,
            "rollout": r.rollout,
            "success": int(r.success),
            "steps": r.steps,
            "error": r.error,
            "scene": json.dumps(r.scene, sort_keys=True),
            "random_init": int(bool(pvr.random_init)),
        }
        for r in results
    ]
    _write_rollouts_csv(Path(out_csv), rows)
    title = f"{pvr_name} + {pooling}, {env_cfg.task}, seed {seed} (rollout 0 of each domain)"
    _write_frames_png(Path(out_frames_png), results, title)
    return rows


def eval_config_from_dict(d: dict[str, Any]) -> EvalConfig:
    """Build an ``EvalConfig`` from a config.yaml ``evaluate:`` section (unknown keys raise)."""
    known = set(EvalConfig.__dataclass_fields__)
    unknown = set(d) - known
    if unknown:
        raise ValueError(f"unknown evaluate keys {sorted(unknown)}; valid keys: {sorted(known)}")
    d = dict(d)
    if "domains" in d:
        d["domains"] = tuple(d["domains"])
    return EvalConfig(**d)

