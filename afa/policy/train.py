"""Stage ``train``: behaviour cloning of pooling + MLP policies on cached PVR features.

``train_policies(features, demos, pooling, pooling_params, seeds, cfg, out_dirs)`` reads the feature cache
(:mod:`afa.io.features`) and the demos (:mod:`afa.io.demos`) once into memory (float16 tokens are cast to
float32 once where they fit in ``PRECAST_TOKENS_BYTES``, else per batch), trains on every frame of the demos
and, when the validation demonstrations are given (``demos.n_val_episodes`` > 0: their own layouts and file),
logs their loss. Every seed trains in one process through a seed strategy (:mod:`afa.policy.seeds`: stacked
parameters on a GPU, one after another on a CPU); a job given several cores runs this once per seed in worker
processes instead (:mod:`afa.policy.parallel_seeds`).
Writes per seed: ``policy.pt`` (:mod:`afa.io.checkpoint`), ``train_curve.csv`` and ``train_curve.png``, each
atomically (a killed job leaves no file a rerun would trust).
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

import afa
from afa.core.config import TrainConfig
from afa.core.utils import resolve_device, stable_hash
from afa.io import demos as demos_file
from afa.io import features as features_file
from afa.policy.curve import write_curve
from afa.policy.model import ACTION_NORMS, Policy, save_policy
from afa.policy.normalise import feature_stats
from afa.policy.pooling import Pooling, create_pooling
from afa.policy.seeds import make_strategy

__all__ = ["TrainConfig", "TrainData", "load_training_data", "fit", "train_policies", "lr_at"]
log = logging.getLogger("afa.policy.train")


def lr_at(step: int, cfg: TrainConfig, pooling: str | None = None) -> float:
    """Learning rate of (0-based) optimiser step ``step``.

    A pooling that ``cfg.scheduled`` (every pooling when ``pooling`` is None) warms up linearly over
    ``cfg.warmup_steps`` and then follows ``cfg.schedule`` ("cosine": decay to 0 at ``cfg.steps``;
    "constant": ``cfg.lr``); any other pooling trains at the constant ``cfg.lr``.
    """
    if pooling is not None and not cfg.scheduled(pooling):
        return cfg.lr
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    if cfg.schedule == "constant":
        return cfg.lr
    progress = (step - cfg.warmup_steps) / max(1, cfg.steps - cfg.warmup_steps)
    return cfg.lr * 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))


# -- data -----------------------------------------------------------------------------------------------
@dataclass
class TrainData:
    """Everything training reads, in memory. tokens stay float16 here (``_Inputs`` casts); None when not needed."""

    global_feat: torch.Tensor  # (N, C) float32
    tokens: torch.Tensor | None  # (N, L, C) float16
    proprio: torch.Tensor  # (N, P) float32
    actions: torch.Tensor  # (N, A) float32
    episode: np.ndarray  # (N,) int
    grid: tuple[int, int] | None = None
    num_tokens: int | None = None  # local tokens per frame (L)
    attrs: dict[str, Any] = field(default_factory=dict)  # the feature cache's decoded attrs
    demos_attrs: dict[str, Any] = field(default_factory=dict)


def _check_finite(arr: np.ndarray, what: str, block: int = 512) -> None:
    """Raise ValueError naming the dataset and first bad frame if it holds NaN or inf (blockwise)."""
    for start in range(0, len(arr), block):
        chunk = torch.from_numpy(np.asarray(arr[start : start + block]))
        ok = torch.isfinite(chunk).reshape(len(chunk), -1).all(dim=1)
        if not bool(ok.all()):
            frame = start + int((~ok).nonzero()[0, 0])
            raise ValueError(f"{what} holds NaN or inf (first at frame {frame}); rebuild it")


def load_training_data(features_path: str | os.PathLike, demos_path: str | os.PathLike, need_tokens: bool = True) -> TrainData:
    """Read the feature cache and the demos (same frame order) into memory, checking they belong together."""
    feats = features_file.load_features(features_path, tokens=need_tokens, attention=False)
    demos = demos_file.read_demos(demos_path, ("proprio", "actions", "episode"))
    n = len(feats)
    if len(demos["actions"]) != n or not np.array_equal(feats.episode, demos["episode"]):
        raise ValueError(
            f"{features_path} ({n} frames) does not match the frames of {demos_path} "
            f"({len(demos['actions'])} frames); rebuild the features from these demos"
        )
    if feats.attrs.get("task") and demos["attrs"].get("task") and feats.attrs["task"] != demos["attrs"]["task"]:
        raise ValueError(f"{features_path} was made for task {feats.attrs['task']!r} but {demos_path} is "
                         f"{demos['attrs']['task']!r}")  # fmt: skip
    checks = [(feats.global_feat, f"{features_path}:global"), (demos["proprio"], f"{demos_path}:proprio"),
              (demos["actions"], f"{demos_path}:actions")]  # fmt: skip
    if need_tokens:
        checks.append((feats.tokens, f"{features_path}:tokens"))
    for arr, what in checks:
        _check_finite(arr, what)
    header = features_file.read_header(features_path)
    return TrainData(
        global_feat=torch.from_numpy(feats.global_feat),
        tokens=torch.from_numpy(feats.tokens) if need_tokens else None,
        proprio=torch.from_numpy(demos["proprio"].astype(np.float32, copy=False)),
        actions=torch.from_numpy(demos["actions"].astype(np.float32, copy=False)),
        episode=demos["episode"].astype(np.int64),
        grid=feats.grid,
        num_tokens=header.num_tokens,
        attrs=feats.attrs,
        demos_attrs=demos["attrs"],
    )


# -- training -------------------------------------------------------------------------------------------
class _Batches:
    """Minibatch indices into the training frames for one seed: reshuffled epochs (drop the last partial)."""

    def __init__(self, n: int, batch: int, seed: int) -> None:
        self.n, self.batch = n, batch
        self.gen = torch.Generator().manual_seed(stable_hash("batches", seed))
        self.perm = torch.empty(0, dtype=torch.long)
        self.pos = 0

    def next(self) -> torch.Tensor:
        if self.n < self.batch:  # a tiny dataset: sample with replacement
            return torch.randint(self.n, (self.batch,), generator=self.gen)
        if self.pos + self.batch > len(self.perm):
            self.perm, self.pos = torch.randperm(self.n, generator=self.gen), 0
        out = self.perm[self.pos : self.pos + self.batch]
        self.pos += self.batch
        return out


def build_policy(seed: int, pooling: str, in_features: int, grid: tuple[int, int] | None,
                 pooling_params: dict[str, Any], cfg: TrainConfig, proprio_dim: int = 4, action_dim: int = 4) -> Policy:
    """A freshly initialised policy whose weights depend only on ``seed`` (built on CPU)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        pool: Pooling = create_pooling(pooling, in_features, grid, **pooling_params)
        return Policy(pool, proprio_dim=proprio_dim, action_dim=action_dim, hidden=cfg.hidden, action_std=cfg.action_std)


@dataclass
class SeedResult:
    seed: int
    policy: Policy
    curve: list[dict[str, float]]


PRECAST_TOKENS_BYTES = 2 << 30
"""Float16 tokens are cast to float32 once, up front, when the float32 copy fits in this many bytes (on a CPU:
the default run's caches, 0.1-0.2 GB); larger caches (the paper grid's) stay float16 and are cast per batch.
The cast is exact either way, so the batches, and every number trained from them, are the same bits; a
float32 batch is a plain gather, 3-4 x cheaper than gathering float16 and casting (bench/README.md)."""


class _Inputs:
    """The training tensors on the device; ``gather`` turns frame indices into model inputs."""

    def __init__(self, data: TrainData, uses_tokens: bool, device: torch.device, policy: Policy) -> None:
        self.tokens = data.tokens.to(device) if uses_tokens else None
        if self.tokens is not None and device.type == "cpu" and self.tokens.numel() * 4 <= PRECAST_TOKENS_BYTES:
            self.tokens = self.tokens.float()  # exact: float16 -> float32 loses nothing
        self.g, self.p = data.global_feat.to(device), data.proprio.to(device)
        self.a = policy.target_action(data.actions.to(device), self.p)  # the training target (identity for "none")

    def gather(self, idx: torch.Tensor) -> tuple[Any, torch.Tensor, torch.Tensor, torch.Tensor]:
        tok = self.tokens[idx].float() if self.tokens is not None else None  # float16 cache -> float32 per batch
        return tok, self.g[idx], self.p[idx], self.a[idx]


def _val_losses(strategy: Any, inputs: _Inputs, val_idx: np.ndarray, n_seeds: int, batch: int, device: Any) -> list[float]:
    if len(val_idx) == 0:
        return [float("nan")] * n_seeds
    tot = torch.zeros(n_seeds, dtype=torch.float64, device=device)
    vi = torch.as_tensor(val_idx, device=device)
    for start in range(0, len(vi), batch):
        tok, g, pr, a = inputs.gather(vi[start : start + batch])
        tot += ((strategy.predict_shared(tok, g, pr) - a) ** 2).sum(dim=(1, 2)).double()  # (S,)
    return (tot / (len(val_idx) * inputs.a.shape[1])).tolist()


def _init_policies(data: TrainData, pooling: str, pooling_params: dict[str, Any], seeds: list[int],
                   cfg: TrainConfig, train_idx: np.ndarray, device: torch.device, action_norm: str) -> list[Policy]:
    policies = [build_policy(s, pooling, int(data.global_feat.shape[1]), data.grid, pooling_params, cfg,
                             data.proprio.shape[1], data.actions.shape[1]) for s in seeds]  # fmt: skip
    if policies[0].pooling.uses_tokens:
        if data.tokens is None:
            raise ValueError(f"pooling {pooling!r} needs the local tokens; they were not loaded")
        policies[0].pooling.check_tokens(int(data.tokens.shape[1]))
    pmean = data.proprio[train_idx].mean(0)
    pstd = data.proprio[train_idx].std(0, unbiased=False)
    feats = None
    if cfg.feature_norm:
        feats = feature_stats(data.global_feat, data.tokens if policies[0].pooling.uses_tokens else None, train_idx)
    for p in policies:
        p.set_proprio_stats(pmean, pstd)
        if feats is not None:
            p.set_feature_stats(*feats)
        p.fit_action_norm(action_norm, data.actions[train_idx], data.proprio[train_idx])
        p.to(device).train()
    return policies


def _concat(data: TrainData, val: TrainData) -> TrainData:
    """``data`` followed by the frames of ``val`` (same PVR, same token layout: checked)."""
    if val.global_feat.shape[1:] != data.global_feat.shape[1:] or val.grid != data.grid or (
        (data.tokens is None) != (val.tokens is None)
    ) or (data.tokens is not None and val.tokens.shape[1:] != data.tokens.shape[1:]):
        raise ValueError("the validation features do not have the training features' shapes; rebuild them with "
                         "the same PVR")  # fmt: skip
    t, vt = data.demos_attrs.get("task"), val.demos_attrs.get("task")
    if t and vt and t != vt:
        raise ValueError(f"validation demonstrations are of task {vt!r}, training ones of {t!r}")
    for key in ("pvr", "weights_sha256"):
        if key in data.attrs and key in val.attrs and data.attrs[key] != val.attrs[key]:
            raise ValueError(f"validation features were made with {key} {val.attrs[key]!r}, training features "
                             f"with {data.attrs[key]!r}; rebuild them with the same PVR")  # fmt: skip
    cat = torch.cat
    return TrainData(
        global_feat=cat([data.global_feat, val.global_feat]),
        tokens=None if data.tokens is None else cat([data.tokens, val.tokens]),
        proprio=cat([data.proprio, val.proprio]),
        actions=cat([data.actions, val.actions]),
        episode=np.concatenate([data.episode, val.episode + (int(data.episode.max()) + 1 if len(data.episode) else 0)]),
        grid=data.grid, num_tokens=data.num_tokens, attrs=data.attrs, demos_attrs=data.demos_attrs,
    )


def fit(data: TrainData, pooling: str, seeds: Sequence[int], cfg: TrainConfig, pooling_params: dict[str, Any] | None = None,
        stacked: bool | None = None, progress: bool = True, action_norm: str = "none",
        val_data: TrainData | None = None) -> list[SeedResult]:
    """Train one policy per seed on every frame of ``data``; ``stacked`` (default: several seeds on a GPU)
    picks the strategy.

    ``val_data`` (frames of other episodes, e.g. the validation demonstrations) gives the curve's
    validation loss; without it the validation loss is NaN. ``action_norm`` is one of :data:`ACTION_NORMS`;
    the policies store it and un-normalise in ``act``.
    """
    if action_norm not in ACTION_NORMS:
        raise ValueError(f"unknown action_norm {action_norm!r}; allowed: {', '.join(ACTION_NORMS)}")
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct and non-empty, got {seeds}")
    device = torch.device(resolve_device(cfg.device))
    stacked = (len(seeds) > 1 and device.type == "cuda") if stacked is None else stacked
    if len(data.actions) == 0:
        raise ValueError("no training frames")
    train_idx = np.arange(len(data.actions))
    val_idx = train_idx[:0]
    if val_data is not None and len(val_data.actions):
        data = _concat(data, val_data)  # the validation frames after the training ones; never trained on
        val_idx = np.arange(len(train_idx), len(data.actions))
    policies = _init_policies(data, pooling, dict(pooling_params or {}), seeds, cfg, train_idx, device, action_norm)
    inputs = _Inputs(data, policies[0].pooling.uses_tokens, device, policies[0])
    strategy = make_strategy(policies, cfg.lr, cfg.weight_decay, stacked)
    train_idx_t = torch.as_tensor(train_idx, device=device)
    samplers = [_Batches(len(train_idx), cfg.batch_size, s) for s in seeds]
    curves: list[list[dict[str, float]]] = [[] for _ in seeds]
    run_sum, run_n, t0 = torch.zeros(len(seeds), dtype=torch.float64, device=device), 0, time.perf_counter()
    for step in range(cfg.steps):
        lr = lr_at(step, cfg, pooling)
        idx = train_idx_t[torch.stack([b.next() for b in samplers]).to(device)]  # (S, B)
        losses = strategy.step([inputs.gather(idx[k]) for k in range(len(seeds))], lr)
        if not bool(torch.isfinite(losses).all()):
            bad = [s for s, v in zip(seeds, losses.tolist()) if not math.isfinite(v)]
            raise FloatingPointError(f"training loss became NaN/inf at step {step + 1} for seed(s) {bad} (pooling "
                                     f"{pooling!r}, lr {lr:.3g}); lower train.lr or check the feature cache")  # fmt: skip
        run_sum += losses.double()
        run_n += 1
        if (step + 1) % cfg.eval_every == 0 or step + 1 == cfg.steps:
            vals = _val_losses(strategy, inputs, val_idx, len(seeds), cfg.batch_size, device)
            means = [float(run_sum[k]) / run_n for k in range(len(seeds))]
            for k in range(len(seeds)):
                curves[k].append({"step": step + 1, "lr": lr, "train_loss": means[k], "val_loss": vals[k]})
            if progress:
                log.info("pooling %s step %d/%d (%.1f steps/s) train %s val %s", pooling, step + 1, cfg.steps,
                         (step + 1) / (time.perf_counter() - t0), " ".join(f"{v:.4g}" for v in means),
                         " ".join(f"{v:.4g}" for v in vals))  # fmt: skip
            run_sum.zero_()
            run_n = 0
    return [SeedResult(s, p.cpu().eval(), c) for s, p, c in zip(seeds, strategy.policies(), curves)]


# -- outputs --------------------------------------------------------------------------------------------
def _probe(features_path: str | os.PathLike, pooling: str, pooling_params: dict[str, Any]) -> Pooling:
    """Fail before reading gigabytes if the pooling cannot apply to this PVR's tokens (from the header)."""
    header = features_file.read_header(features_path)
    probe = create_pooling(pooling, header.embed_dim, header.grid, **pooling_params)
    if probe.uses_tokens:
        if not header.has_tokens:
            raise ValueError(f"{features_path} has no local 'tokens'; pooling {pooling!r} needs them")
        probe.check_tokens(int(header.num_tokens))
    return probe


def _checkpoint_config(res: SeedResult, data: TrainData, val: TrainData | None, cfg: TrainConfig, pvr: str,
                       task: str, action_norm: str) -> dict[str, Any]:  # fmt: skip
    """The config a seed's checkpoint records: inputs, training settings, data sizes, final losses, versions."""
    last = res.curve[-1]
    config = {
        "pvr": pvr, "task": task, "seed": res.seed, "feature_tokens": data.num_tokens,
        "features_attrs": {k: data.attrs[k] for k in features_file.CHECKPOINT_ATTRS if k in data.attrs},
        "train": {**asdict(cfg), "hidden": list(cfg.hidden)},
        "train_frames": int(len(data.actions)), "train_episodes": int(len(np.unique(data.episode))),
        "val_frames": int(len(val.actions)) if val is not None else 0,
        "val_episodes": int(len(np.unique(val.episode))) if val is not None else 0,
        "final_train_loss": last["train_loss"], "final_val_loss": last["val_loss"],
        "afa_version": afa.__version__, "torch_version": str(torch.__version__),
    }  # fmt: skip
    if action_norm != "none":
        config["action_norm"] = action_norm
    if action_norm == "relative":  # where deployment clamps the targets (the normalisation is of offsets)
        config["action_bounds"] = {"low": data.actions.amin(0).tolist(), "high": data.actions.amax(0).tolist()}
    if "lerobot" in data.demos_attrs:  # a dataset imported from LeRobot: what deployment needs
        config["lerobot"] = json.loads(data.demos_attrs["lerobot"])
    return config


def train_policies(
    features_path: str | os.PathLike,
    demos_path: str | os.PathLike,
    pooling: str,
    seeds: Sequence[int],
    cfg: TrainConfig,
    out_dirs: Sequence[str | os.PathLike],
    pooling_params: dict[str, Any] | None = None,
    progress: bool = True,
    stacked: bool | None = None,
    action_norm: str = "none",
    val_features_path: str | os.PathLike | None = None,
    val_demos_path: str | os.PathLike | None = None,
) -> list[dict[str, Any]]:
    """Train ``pooling`` policies for every seed on one (PVR, task) feature cache; one output folder per seed.

    Args:
        features_path: results/features/{pvr}/{task}.h5. demos_path: results/demos/{task}.h5.
        pooling: registry key (``global``, ``ss``, ``tl``, ``afa``). seeds: one per output folder.
        cfg: TrainConfig. out_dirs: results/policies/{pvr}/{pooling}/{task}/seed{seed}/, same order as seeds.
        pooling_params: the pooling's constructor arguments (config ``pooling_params[pooling]``).
        stacked: stack all seeds in one vmapped model (default: several seeds on a GPU).
        action_norm: "none" (sim actions in [-1, 1]) or "minmax" (see ``fit``); recorded in the checkpoint
            only when it is not "none", together with the demos' ``lerobot`` attribute (names, fps, camera).
        val_features_path, val_demos_path: the validation demonstrations (results/demos/{task}-val.h5) and
            their features (results/features/{pvr}/{task}-val.h5), both or neither; they give the validation
            loss only. Training uses every frame of ``demos_path``.
    Returns:
        per seed, the checkpoint config (includes the final train/validation losses).
    Raises:
        ValueError before training for an unknown pooling, a pooling that cannot apply to the PVR's
        tokens, mismatched or non-finite inputs; FloatingPointError if the loss becomes NaN/inf.
    """
    if len(out_dirs) != len(seeds):
        raise ValueError(f"{len(seeds)} seeds but {len(out_dirs)} output folders")
    pooling_params = dict(pooling_params or {})
    probe = _probe(features_path, pooling, pooling_params)
    if (val_features_path is None) != (val_demos_path is None):
        raise ValueError("give both val_features_path and val_demos_path, or neither")
    t0 = time.perf_counter()
    data = load_training_data(features_path, demos_path, need_tokens=probe.uses_tokens)
    val = None
    if val_features_path is not None:
        val = load_training_data(val_features_path, val_demos_path, need_tokens=probe.uses_tokens)
    t1 = time.perf_counter()
    results = fit(data, pooling, seeds, cfg, pooling_params, stacked=stacked, progress=progress,
                  action_norm=action_norm, val_data=val)  # fmt: skip
    t2 = time.perf_counter()
    task = data.demos_attrs.get("task") or Path(features_path).stem
    pvr = data.attrs.get("pvr") or Path(features_path).parent.name
    configs = []
    for res, out in zip(results, out_dirs):
        out = Path(out)
        config = _checkpoint_config(res, data, val, cfg, pvr, task, action_norm)
        write_curve(out, res.curve, f"{pvr} / {pooling} / {task} / seed {res.seed}")
        save_policy(out / "policy.pt", res.policy, config)  # last: its presence means the job finished
        configs.append({**config, **res.policy.model_config()})
    log.info("pooling %s: seconds per phase: %s", pooling, json.dumps({"load": round(t1 - t0, 2), "fit": round(t2 - t1, 2),
             "write": round(time.perf_counter() - t2, 2)}))  # fmt: skip
    return configs
