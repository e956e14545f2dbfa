"""Stage ``train``: behaviour cloning of pooling + MLP policies on cached PVR features.

``train_policies(features, demos, pooling, seeds, cfg, out_dirs)`` reads the feature cache and the demos
once into memory (tokens stay float16 and are cast per batch), splits the frames by episode into train
and validation (deterministic, the same for every seed), and trains every seed in one process:
the seeds' parameters are stacked (``torch.func.stack_module_state``) and one vmapped
``functional_call`` runs them all on their own minibatches. Adam's update is elementwise, so one Adam
over the stacked tensors is exactly one Adam per seed. Each seed's randomness (initial weights,
minibatch order) comes only from that seed, so a seed trained with others matches the seed trained alone
up to floating-point summation order (vmapped matmuls run as batched kernels, whose accumulation
order may differ from the unbatched ones in the last bits; tests bound the difference).

Writes per seed: ``policy.pt`` (state_dict + plain config), ``train_curve.csv``, ``train_curve.png``,
each atomically (a killed job leaves no file a rerun would trust).
"""

from __future__ import annotations

import copy
import csv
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
from afa.io import atomic_path, plain_value, require_file
from afa.policy import Policy, save_policy
from afa.pooling import Pooling, create_pooling, list_poolings
from afa.utils import stable_hash

__all__ = ["TrainConfig", "TrainData", "load_training_data", "fit", "train_policies", "lr_at", "split_episodes"]

log = logging.getLogger("afa.train")


@dataclass
class TrainConfig:
    """Hyper-parameters of policy training (paper: batch 128, 80K steps, cosine schedule with warm-up).

    Attributes:
        steps: optimiser steps. batch_size: frames per step and seed.
        lr: peak learning rate of Adam (the paper does not give it; 1e-4 as the closest peer, PVM-Robotics).
        warmup_steps: linear warm-up from lr/warmup_steps to lr, then cosine decay to 0 at ``steps``.
        weight_decay: Adam's L2 penalty. hidden: MLP hidden widths. action_std: fixed Gaussian std.
        val_fraction: fraction of episodes held out for the validation loss (0 = none).
        tl_tokens: TokenLearner's M. ss_keypoints: Spatial Softmax keypoints K (0 = every channel).
        pooling_kwargs: further keyword arguments of ``create_pooling`` (override the two above).
        eval_every: steps between rows of the training curve (validation loss, mean train loss).
        device: "cpu" or "cuda[:n]".
    """

    steps: int = 80_000
    batch_size: int = 128
    lr: float = 1e-4
    warmup_steps: int = 1000
    weight_decay: float = 0.0
    hidden: tuple[int, ...] = (256, 256, 256)
    action_std: float = 0.1
    val_fraction: float = 0.1
    tl_tokens: int = 8
    ss_keypoints: int = 32
    pooling_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_every: int = 1000
    device: str = "cpu"

    def __post_init__(self) -> None:
        def bad(name: str, allowed: str) -> ValueError:
            return ValueError(f"TrainConfig.{name} = {getattr(self, name)!r} is invalid; allowed: {allowed}")

        for name in ("steps", "batch_size", "tl_tokens", "eval_every"):
            if isinstance(getattr(self, name), bool) or int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise bad(name, "an integer >= 1")
            setattr(self, name, int(getattr(self, name)))
        if int(self.ss_keypoints) != self.ss_keypoints or self.ss_keypoints < 0:
            raise bad("ss_keypoints", "an integer >= 0 (0 = one keypoint per channel)")
        self.ss_keypoints = int(self.ss_keypoints)
        if int(self.warmup_steps) != self.warmup_steps or not 0 <= self.warmup_steps <= self.steps:
            raise bad("warmup_steps", f"an integer in [0, steps={self.steps}]")
        self.warmup_steps = int(self.warmup_steps)
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise bad("lr", "a finite number > 0")
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise bad("weight_decay", "a finite number >= 0")
        if not (math.isfinite(self.action_std) and self.action_std > 0):
            raise bad("action_std", "a finite number > 0")
        if not 0 <= self.val_fraction < 1:
            raise bad("val_fraction", "a number in [0, 1)")
        try:
            self.hidden = tuple(int(h) for h in self.hidden)
        except (TypeError, ValueError):
            raise bad("hidden", "a non-empty list of positive integers") from None
        if not self.hidden or min(self.hidden) < 1:
            raise bad("hidden", "a non-empty list of positive integers")
        if not isinstance(self.pooling_kwargs, dict):
            raise bad("pooling_kwargs", "a mapping of create_pooling keyword arguments")
        if not (self.device == "cpu" or self.device == "cuda" or self.device.startswith("cuda:")):
            raise bad("device", '"cpu", "cuda" or "cuda:<n>"')

    def pooling_kwargs_for(self, pooling: str) -> dict[str, Any]:
        """The create_pooling keyword arguments this config implies for ``pooling``."""
        kw: dict[str, Any] = {}
        if pooling == "tl":
            kw["num_tokens"] = self.tl_tokens
        elif pooling == "ss":
            kw["keypoints"] = self.ss_keypoints or None
        return {**kw, **self.pooling_kwargs}


def lr_at(step: int, cfg: TrainConfig) -> float:
    """Learning rate of (0-based) optimiser step ``step``: linear warm-up, then cosine decay to 0."""
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    progress = (step - cfg.warmup_steps) / max(1, cfg.steps - cfg.warmup_steps)
    return cfg.lr * 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))


# -- data -----------------------------------------------------------------------------------------------
@dataclass
class TrainData:
    """Everything training reads, in memory. tokens stay float16 (cast per batch); None for ``pvr``."""

    global_feat: torch.Tensor  # (N, C) float32
    tokens: torch.Tensor | None  # (N, L, C) float16
    proprio: torch.Tensor  # (N, P) float32
    actions: torch.Tensor  # (N, A) float32
    episode: np.ndarray  # (N,) int
    grid: tuple[int, int] | None = None
    num_tokens: int | None = None
    attrs: dict[str, Any] = field(default_factory=dict)  # the feature cache's attrs (plain values)
    demos_attrs: dict[str, Any] = field(default_factory=dict)


def _check_finite(arr: Any, what: str, block: int = 512) -> None:
    """Raise ValueError naming the dataset and first bad frame if it holds NaN or inf (blockwise)."""
    for start in range(0, len(arr), block):
        chunk = torch.from_numpy(np.asarray(arr[start : start + block]))
        ok = torch.isfinite(chunk).reshape(len(chunk), -1).all(dim=1)
        if not bool(ok.all()):
            frame = start + int((~ok).nonzero()[0, 0])
            raise ValueError(f"{what} holds NaN or inf (first at frame {frame}); rebuild it")


def load_training_data(features_path: str | os.PathLike, demos_path: str | os.PathLike, need_tokens: bool = True) -> TrainData:
    """Read the feature cache and the demos (same frame order) into memory, checking they belong together."""
    import h5py

    features_path, demos_path = Path(features_path), Path(demos_path)
    require_file(features_path, "the 'features' rule")
    require_file(demos_path, "the 'demos' rule")
    with h5py.File(features_path, "r") as f, h5py.File(demos_path, "r") as d:
        for name in ("global", "episode"):
            if name not in f:
                raise ValueError(f"{features_path} has no dataset {name!r}; is it a feature cache?")
        for name in ("proprio", "actions", "episode"):
            if name not in d:
                raise ValueError(f"{demos_path} has no dataset {name!r}; is it a demos file?")
        n = f["global"].shape[0]
        if d["actions"].shape[0] != n or not np.array_equal(f["episode"][...], d["episode"][...]):
            raise ValueError(
                f"{features_path} ({n} frames) does not match the frames of {demos_path} "
                f"({d['actions'].shape[0]} frames); rebuild the features from these demos"
            )
        if need_tokens and "tokens" not in f:
            raise ValueError(f"{features_path} has no local 'tokens'; this pooling needs them")
        checks = [(f["global"], f"{features_path}:global"), (d["proprio"], f"{demos_path}:proprio"),
                  (d["actions"], f"{demos_path}:actions")]
        if need_tokens:
            checks.append((f["tokens"], f"{features_path}:tokens"))
        for ds, what in checks:
            _check_finite(ds, what)
        attrs = {k: plain_value(v) for k, v in f.attrs.items()}
        demos_attrs = {k: plain_value(v) for k, v in d.attrs.items()}
        tokens = torch.from_numpy(f["tokens"][...].astype(np.float16, copy=False)) if need_tokens else None
        num_tokens = int(f["tokens"].shape[1]) if "tokens" in f else None
        data = TrainData(
            global_feat=torch.from_numpy(f["global"][...].astype(np.float32, copy=False)),
            tokens=tokens,
            proprio=torch.from_numpy(d["proprio"][...].astype(np.float32, copy=False)),
            actions=torch.from_numpy(d["actions"][...].astype(np.float32, copy=False)),
            episode=d["episode"][...].astype(np.int64),
            num_tokens=num_tokens,
            attrs=attrs,
            demos_attrs=demos_attrs,
        )
    if attrs.get("task") and demos_attrs.get("task") and attrs["task"] != demos_attrs["task"]:
        raise ValueError(f"{features_path} was made for task {attrs['task']!r} but {demos_path} is {demos_attrs['task']!r}")
    g = attrs.get("grid")
    data.grid = (int(g[0]), int(g[1])) if g is not None and len(g) == 2 and min(g) > 0 else None
    return data


def split_episodes(episode: np.ndarray, val_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """(train frame indices, val frame indices), split by episode, independent of the seed.

    round(val_fraction * E) episodes (at least 1 if val_fraction > 0 and E > 1, never all), evenly spaced
    over the sorted episode ids, go to validation.
    """
    eps = np.unique(episode)
    n_val = 0
    if val_fraction > 0 and len(eps) > 1:
        n_val = int(min(len(eps) - 1, max(1, round(val_fraction * len(eps)))))
    val_eps = eps[np.round(np.linspace(0, len(eps) - 1, n_val)).astype(int)] if n_val else eps[:0]
    is_val = np.isin(episode, val_eps)
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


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
                 pooling_kwargs: dict[str, Any], cfg: TrainConfig, proprio_dim: int = 4, action_dim: int = 4) -> Policy:
    """A freshly initialised policy whose weights depend only on ``seed`` (built on CPU)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        pool: Pooling = create_pooling(pooling, in_features, grid, **pooling_kwargs)
        return Policy(pool, proprio_dim=proprio_dim, action_dim=action_dim, hidden=cfg.hidden, action_std=cfg.action_std)


@dataclass
class SeedResult:
    seed: int
    policy: Policy
    curve: list[dict[str, float]]


ACTION_NORMS = ("none", "minmax")


def fit(data: TrainData, pooling: str, seeds: Sequence[int], cfg: TrainConfig, batched: bool | None = None,
        progress: bool = True, action_norm: str = "none") -> list[SeedResult]:
    """Train one policy per seed on ``data``; ``batched`` (default: when there are several seeds) stacks them.

    ``action_norm="minmax"`` maps each action dimension's training-split [min, max] onto the tanh's [-1, 1]
    (real arms' joint targets); the policies store it and un-normalise in ``act``. "none" (sim) trains on
    the actions as they are.
    """
    if action_norm not in ACTION_NORMS:
        raise ValueError(f"unknown action_norm {action_norm!r}; allowed: {', '.join(ACTION_NORMS)}")
    if pooling not in list_poolings():
        raise ValueError(f"unknown pooling {pooling!r}; known poolings: {', '.join(list_poolings())}")
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct and non-empty, got {seeds}")
    batched = len(seeds) > 1 if batched is None else batched
    device = torch.device(cfg.device)
    kw = cfg.pooling_kwargs_for(pooling)
    in_features = int(data.global_feat.shape[1])
    policies = [build_policy(s, pooling, in_features, data.grid, kw, cfg, data.proprio.shape[1], data.actions.shape[1])
                for s in seeds]
    uses_tokens = policies[0].pooling.uses_tokens
    if uses_tokens:
        if data.tokens is None:
            raise ValueError(f"pooling {pooling!r} needs the local tokens; they were not loaded")
        policies[0].pooling.check_tokens(int(data.tokens.shape[1]))
    train_idx, val_idx = split_episodes(data.episode, cfg.val_fraction)
    if len(train_idx) == 0:
        raise ValueError("no training frames")
    pmean = data.proprio[train_idx].mean(0)
    pstd = data.proprio[train_idx].std(0, unbiased=False)
    for p in policies:
        p.set_proprio_stats(pmean, pstd)
        if action_norm == "minmax":
            p.set_action_range(data.actions[train_idx].amin(0), data.actions[train_idx].amax(0))
        p.to(device).train()

    tokens = data.tokens.to(device) if uses_tokens else None
    gfeat, prop, acts = data.global_feat.to(device), data.proprio.to(device), data.actions.to(device)
    acts = policies[0].normalise_action(acts)  # the training target, in [-1, 1] (identity for "none")
    train_idx_t = torch.as_tensor(train_idx, device=device)
    samplers = [_Batches(len(train_idx), cfg.batch_size, s) for s in seeds]
    S = len(seeds)

    if batched:
        from torch.func import functional_call, stack_module_state, vmap

        params, buffers = stack_module_state(policies)
        base = copy.deepcopy(policies[0]).to("meta")

        def one(p: dict, b: dict, tok: torch.Tensor | None, g: torch.Tensor, pr: torch.Tensor) -> torch.Tensor:
            return functional_call(base, (p, b), (tok, g, pr))

        def forward(tok, g, pr, shared: bool = False):  # (S, B, ...) inputs, or shared (B, ...) ones
            d = None if shared else 0
            return vmap(one, in_dims=(0, 0, None if tok is None else d, d, d))(params, buffers, tok, g, pr)

        opt = torch.optim.Adam(list(params.values()), lr=cfg.lr, weight_decay=cfg.weight_decay)
    else:
        opt_list = [torch.optim.Adam(p.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay) for p in policies]

    def gather(idx: torch.Tensor):  # frame indices (..., B) -> model inputs
        tok = tokens[idx].float() if tokens is not None else None  # float16 cache -> float32 per batch
        return tok, gfeat[idx], prop[idx], acts[idx]

    @torch.no_grad()
    def val_losses() -> list[float]:
        if len(val_idx) == 0:
            return [float("nan")] * S
        tot = torch.zeros(S, dtype=torch.float64, device=device)
        vi = torch.as_tensor(val_idx, device=device)
        for start in range(0, len(vi), cfg.batch_size):
            tok, g, pr, a = gather(vi[start : start + cfg.batch_size])
            if batched:
                pred = forward(tok, g, pr, shared=True)  # (S, b, A)
                tot += ((pred - a) ** 2).sum(dim=(1, 2)).double()
            else:
                for k, p in enumerate(policies):
                    tot[k] += ((p(tok, g, pr) - a) ** 2).sum().double()
        return (tot / (len(val_idx) * acts.shape[1])).tolist()

    curves: list[list[dict[str, float]]] = [[] for _ in seeds]
    run_sum = torch.zeros(S, dtype=torch.float64, device=device)
    run_n = 0
    t0 = time.perf_counter()
    for step in range(cfg.steps):
        lr = lr_at(step, cfg)
        idx = train_idx_t[torch.stack([b.next() for b in samplers]).to(device)]  # (S, B)
        if batched:
            for group in opt.param_groups:
                group["lr"] = lr
            tok, g, pr, a = gather(idx)
            pred = forward(tok, g, pr)  # (S, B, A)
            losses = ((pred - a) ** 2).mean(dim=(1, 2))  # (S,) each seed's own MSE
            opt.zero_grad(set_to_none=True)
            losses.sum().backward()  # d(sum)/d(seed k's params) = d(loss_k)/d(params_k)
            opt.step()
            losses = losses.detach()
        else:
            out = []
            for k, (p, o) in enumerate(zip(policies, opt_list)):
                for group in o.param_groups:
                    group["lr"] = lr
                tok, g, pr, a = gather(idx[k])
                loss = ((p(tok, g, pr) - a) ** 2).mean()
                o.zero_grad(set_to_none=True)
                loss.backward()
                o.step()
                out.append(loss.detach())
            losses = torch.stack(out)
        if not bool(torch.isfinite(losses).all()):
            bad = [s for s, v in zip(seeds, losses.tolist()) if not math.isfinite(v)]
            raise FloatingPointError(
                f"training loss became NaN/inf at step {step + 1} for seed(s) {bad} (pooling {pooling!r}, "
                f"lr {lr:.3g}); lower TrainConfig.lr or check the feature cache"
            )
        run_sum += losses.double()
        run_n += 1
        if (step + 1) % cfg.eval_every == 0 or step + 1 == cfg.steps:
            vals = val_losses()
            for k in range(S):
                curves[k].append({"step": step + 1, "lr": lr, "train_loss": float(run_sum[k]) / run_n, "val_loss": vals[k]})
            if progress:
                rate = (step + 1) / (time.perf_counter() - t0)
                log.info("pooling %s step %d/%d (%.1f steps/s) train %s val %s", pooling, step + 1, cfg.steps, rate,
                         " ".join(f"{float(run_sum[k]) / run_n:.4g}" for k in range(S)),
                         " ".join(f"{v:.4g}" for v in vals))
            run_sum.zero_()
            run_n = 0

    if batched:  # unstack: seed k's slice of every stacked tensor back into its own module
        with torch.no_grad():
            for k, p in enumerate(policies):
                for name, t in p.named_parameters():
                    t.copy_(params[name][k])
                for name, t in p.named_buffers():
                    t.copy_(buffers[name][k])
    return [SeedResult(s, p.cpu().eval(), c) for s, p, c in zip(seeds, policies, curves)]


# -- outputs --------------------------------------------------------------------------------------------
_CURVE_COLUMNS = ("step", "lr", "train_loss", "val_loss")


def _write_curve(out_dir: Path, curve: list[dict[str, float]], title: str) -> None:
    with atomic_path(out_dir / "train_curve.csv") as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=_CURVE_COLUMNS)
            w.writeheader()
            w.writerows(curve)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3), dpi=100)
    steps = [r["step"] for r in curve]
    ax.plot(steps, [r["train_loss"] for r in curve], label="train")
    if any(math.isfinite(r["val_loss"]) for r in curve):
        ax.plot(steps, [r["val_loss"] for r in curve], label="validation")
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("action MSE")
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(out_dir / "train_curve.png") as tmp:
        fig.savefig(tmp)
    plt.close(fig)


_FEATURE_ATTRS = ("pvr", "label", "random_init", "embed_dim", "grid", "num_prefix_tokens", "num_heads",
                  "weights_sha256", "preprocessing", "demos_sha", "task")


def train_policies(
    features_path: str | os.PathLike,
    demos_path: str | os.PathLike,
    pooling: str,
    seeds: Sequence[int],
    cfg: TrainConfig,
    out_dirs: Sequence[str | os.PathLike],
    progress: bool = True,
    batched: bool | None = None,
    action_norm: str = "none",
) -> list[dict[str, Any]]:
    """Train ``pooling`` policies for every seed on one (PVR, task) feature cache; one output folder per seed.

    Args:
        features_path: results/features/{pvr}/{task}.h5. demos_path: results/demos/{task}.h5.
        pooling: registry key (``pvr``, ``ss``, ``tl``, ``afa``). seeds: one per output folder.
        cfg: TrainConfig. out_dirs: results/policies/{pvr}/{pooling}/{task}/seed{seed}/, same order as seeds.
        batched: stack all seeds in one vmapped model (default: when there are several seeds).
        action_norm: "none" (sim actions in [-1, 1]) or "minmax" (see ``fit``); recorded in the checkpoint
            only when it is not "none", together with the demos' ``lerobot`` attribute (names, fps, camera).
    Returns:
        per seed, the checkpoint config (includes the final train/validation losses).
    Raises:
        ValueError before training for an unknown pooling, a pooling that cannot apply to the PVR's
        tokens, mismatched or non-finite inputs; FloatingPointError if the loss becomes NaN/inf.
    """
    if len(out_dirs) != len(seeds):
        raise ValueError(f"{len(seeds)} seeds but {len(out_dirs)} output folders")
    if pooling not in list_poolings():
        raise ValueError(f"unknown pooling {pooling!r}; known poolings: {', '.join(list_poolings())}")
    kw = cfg.pooling_kwargs_for(pooling)
    # Fail before reading gigabytes if the pooling cannot apply to this PVR's tokens (grid from the attrs).
    import h5py

    with h5py.File(features_path, "r") as f:
        g = plain_value(f.attrs.get("grid"))
        grid = (int(g[0]), int(g[1])) if g is not None and len(g) == 2 and min(g) > 0 else None
        probe = create_pooling(pooling, int(f["global"].shape[1]), grid, **kw)
        if probe.uses_tokens:
            if "tokens" not in f:
                raise ValueError(f"{features_path} has no local 'tokens'; pooling {pooling!r} needs them")
            probe.check_tokens(int(f["tokens"].shape[1]))
    data = load_training_data(features_path, demos_path, need_tokens=probe.uses_tokens)
    results = fit(data, pooling, seeds, cfg, batched=batched, progress=progress, action_norm=action_norm)
    train_idx, val_idx = split_episodes(data.episode, cfg.val_fraction)
    task = data.demos_attrs.get("task") or Path(features_path).stem
    pvr = data.attrs.get("pvr") or Path(features_path).parent.name
    configs = []
    for res, out in zip(results, out_dirs):
        out = Path(out)
        last = res.curve[-1]
        config = {
            "pvr": pvr,
            "task": task,
            "seed": res.seed,
            "num_tokens": data.num_tokens,
            "features_attrs": {k: (data.attrs[k] if data.attrs[k] != "" else None)
                               for k in _FEATURE_ATTRS if k in data.attrs},
            "features_path": str(features_path),
            "demos_path": str(demos_path),
            "train": {**asdict(cfg), "hidden": list(cfg.hidden)},
            "train_frames": int(len(train_idx)),
            "val_episodes": sorted(int(e) for e in np.unique(data.episode[val_idx])),
            "final_train_loss": last["train_loss"],
            "final_val_loss": last["val_loss"],
            "afa_version": afa.__version__,
            "torch_version": str(torch.__version__),
        }
        if action_norm != "none":
            config["action_norm"] = action_norm
        if "lerobot" in data.demos_attrs:  # a dataset imported from LeRobot: what deployment needs
            import json

            config["lerobot"] = json.loads(data.demos_attrs["lerobot"])
        _write_curve(out, res.curve, f"{pvr} / {pooling} / {task} / seed {res.seed}")
        save_policy(out / "policy.pt", res.policy, config)  # last: its presence means the job finished
        configs.append({**config, **res.policy.model_config()})
    return configs
