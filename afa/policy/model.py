"""The behaviour-cloning policy of the paper: pooling -> 4-layer MLP -> tanh mean of a fixed-std Gaussian.

    mean = tanh(MLP([pool(tokens, global), (proprio - mu) / sigma]))      MLP: 4 Linear layers, ReLU
Training minimises the squared error between expert actions and ``mean``; at evaluation ``act`` samples
the Gaussian N(mean, action_std^2) truncated to [-1, 1]^k (or returns the mean with deterministic=True).
Proprioception is normalised with the training split's statistics, kept as buffers (and in the
checkpoint's config), so a loaded policy needs nothing else.

Actions are in [-1, 1] in MetaWorld, so by default the tanh mean is the action. Real arms command joint
targets in their own units: ``set_action_norm`` stores a per-dimension centre and half-range (from the
training split), the network is trained on ``normalise_action(a)`` in [-1, 1] and ``act`` returns
``unnormalise_action(...)``. Without it (the default) nothing changes: no extra buffer, no extra
checkpoint key, so a sim checkpoint is the same file as before.

Relative joint targets (``set_action_relative``): the network predicts each target's offset from the present
joint state (the proprioception, in the same units and order as the actions), normalised the same way;
``target_action`` is the training target and ``act`` returns ``proprio + unnormalise_action(...)``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from afa.io import checkpoint as checkpoint_file
from afa.policy.pooling import Pooling, create_pooling

__all__ = ["Policy", "save_policy", "load_policy", "truncated_normal", "check_features_match", "ACTION_NORMS"]

#: How actions are mapped onto the policy's tanh range: "none" (sim actions are in [-1, 1]), "minmax" (each
#: dimension's training-split [min, max] onto [-1, 1]: real arms' joint targets; un-normalised in ``act``) or
#: "relative" (the same on each target's offset from the present joint state, ``action - proprio``; ``act``
#: adds the state back).
ACTION_NORMS = ("none", "minmax", "relative")

CHECKPOINT_FORMAT = checkpoint_file.FORMAT


def _ndtri_exp(log_p: torch.Tensor) -> torch.Tensor:
    """z with log Phi(z) = log_p (float64), also where Phi(z) underflows.

    ``ndtri(exp(log_p))`` where that is accurate; below log_p = -680 (z < -36) the asymptotic start
    z0 = -sqrt(t - log t - log 2 pi), t = -2 log_p, refined by Newton steps on log_ndtr(z) - log_p.
    """
    deep = log_p < -680.0
    z = torch.special.ndtri(torch.exp(log_p.clamp(min=-680.0)))
    if bool(deep.any()):
        t = -2.0 * log_p[deep]
        zd = -torch.sqrt(t - torch.log(t) - math.log(2.0 * math.pi))
        for _ in range(8):
            lz = torch.special.log_ndtr(zd)
            log_pdf = -0.5 * zd * zd - 0.5 * math.log(2.0 * math.pi)
            zd = zd - (lz - log_p[deep]) / torch.exp(log_pdf - lz)
        z = torch.where(deep, torch.zeros_like(z).masked_scatter(deep, zd), z)
    return z


def truncated_normal(
    mean: torch.Tensor,
    std: float,
    low: float = -1.0,
    high: float = 1.0,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Sample N(mean, std^2) truncated to [low, high] elementwise by inverting the CDF (exact, no rejection).

    Right for any mean, including means many standard deviations outside [low, high]: the inversion runs
    in float64 on log-CDFs (``log_ndtr``), on the side of the distribution where the interval lies (an
    interval above the mean is mirrored below it), so nothing underflows to 0 or rounds to 1 (plain
    ``ndtr`` does below about -8.3 standard deviations). One uniform draw per element from ``generator``:
    the same generator state gives the same samples. The result is clamped to the bounds against the last
    rounding error and returned in ``mean``'s dtype.
    """
    if not std > 0:
        raise ValueError(f"truncated_normal: std must be > 0, got {std}")
    if not low < high:
        raise ValueError(f"truncated_normal: need low < high, got [{low}, {high}]")
    m = mean.detach().double()
    a, b = (low - m) / std, (high - m) / std  # standardised bounds
    flip = a > 0  # interval entirely above the mean: sample the mirror image [-b, -a] and negate
    lo, hi = torch.where(flip, -b, a), torch.where(flip, -a, b)  # now lo <= 0 or lo < hi <= 0
    log_lo, log_hi = torch.special.log_ndtr(lo), torch.special.log_ndtr(hi)
    u = torch.rand(m.shape, generator=generator, dtype=torch.float64, device="cpu").to(m.device)
    u = u.clamp(min=torch.finfo(torch.float64).tiny)
    # p = Phi(lo) + u (Phi(hi) - Phi(lo)) = Phi(hi) (r + u (1 - r)), r = Phi(lo) / Phi(hi) in [0, 1]
    r = torch.exp(log_lo - log_hi)
    z = _ndtri_exp(log_hi + torch.log(r + u * (1.0 - r)))
    z = torch.minimum(torch.maximum(z, lo), hi)
    x = m + std * torch.where(flip, -z, z)
    return x.clamp(low, high).to(mean.dtype)


class Policy(nn.Module):
    """Pooling + MLP policy.

    Args:
        pooling: a Pooling from ``afa.policy.pooling.create_pooling``.
        proprio_dim, action_dim: 4 and 4 in MetaWorld (hand xyz + gripper; dx, dy, dz, grip).
        hidden: widths of the 3 hidden layers (4 Linear layers in all).
        action_std: fixed standard deviation of the action Gaussian.
    """

    def __init__(
        self,
        pooling: Pooling,
        proprio_dim: int = 4,
        action_dim: int = 4,
        hidden: Sequence[int] = (256, 256, 256),
        action_std: float = 0.1,
    ) -> None:
        super().__init__()
        if not action_std > 0:
            raise ValueError(f"Policy: action_std must be > 0, got {action_std}")
        if len(hidden) < 1 or any(int(h) < 1 for h in hidden):
            raise ValueError(f"Policy: hidden must be positive widths, got {hidden}")
        self.pooling = pooling
        self.proprio_dim = int(proprio_dim)
        self.action_dim = int(action_dim)
        self.hidden = tuple(int(h) for h in hidden)
        self.action_std = float(action_std)
        widths = [pooling.out_features + self.proprio_dim, *self.hidden, self.action_dim]
        layers: list[nn.Module] = []
        for k in range(len(widths) - 1):
            layers.append(nn.Linear(widths[k], widths[k + 1]))
            if k < len(widths) - 2:
                layers.append(nn.ReLU())
        self.mlp = nn.Sequential(*layers)
        self.register_buffer("proprio_mean", torch.zeros(self.proprio_dim))
        self.register_buffer("proprio_std", torch.ones(self.proprio_dim))
        # None buffers are left out of state_dict(): a policy without an action norm saves what it always did.
        self.register_buffer("action_center", None)
        self.register_buffer("action_scale", None)
        self.action_relative = False
        # Standardised visual inputs (``set_feature_stats``; None by default: such checkpoints are unchanged).
        for name in ("feature_mean", "feature_std", "token_mean", "token_std"):
            self.register_buffer(name, None)

    @property
    def has_action_norm(self) -> bool:
        return self.action_scale is not None

    def set_action_norm(self, center: Any, scale: Any) -> None:
        """Act in ``center + scale * [-1, 1]`` per dimension (scale floored at 1e-6); stored as buffers."""
        center = torch.as_tensor(center, dtype=torch.float32).reshape(-1)
        scale = torch.as_tensor(scale, dtype=torch.float32).reshape(-1).clamp_min(1e-6)
        if center.shape != (self.action_dim,) or scale.shape != (self.action_dim,):
            raise ValueError(
                f"Policy.set_action_norm: centre and scale must have {self.action_dim} values (action_dim), "
                f"got {tuple(center.shape)} and {tuple(scale.shape)}"
            )
        if not bool(torch.isfinite(center).all() and torch.isfinite(scale).all()):
            raise ValueError("Policy.set_action_norm: centre and scale must be finite")
        device = self.proprio_mean.device
        self.action_center = center.to(device)
        self.action_scale = scale.to(device)

    def set_action_range(self, low: Any, high: Any) -> None:
        """Map the per-dimension range [low, high] (the training split's min and max) onto [-1, 1].

        A dimension that never moved in training (high == low) gets a half-range of 1 of its units rather
        than a vanishing one, which would turn any later deviation into an enormous normalised error.
        """
        low = torch.as_tensor(low, dtype=torch.float32)
        high = torch.as_tensor(high, dtype=torch.float32)
        if bool((high < low).any()):
            raise ValueError("Policy.set_action_range: high must be >= low in every dimension")
        half = (high - low) / 2
        self.set_action_norm((high + low) / 2, torch.where(half > 0, half, torch.ones_like(half)))

    def set_action_relative(self, relative: bool = True) -> None:
        """Predict offsets from the joint state (``proprio``) instead of the targets themselves.

        Needs proprioception of the actions' dimension (the same joints, same units, same order).
        """
        if relative and self.proprio_dim != self.action_dim:
            raise ValueError(
                f"Policy.set_action_relative: relative actions need the joint state in the actions' units, "
                f"but proprio has {self.proprio_dim} values and the actions {self.action_dim}"
            )
        self.action_relative = bool(relative)

    def fit_action_norm(self, kind: str, actions: torch.Tensor, proprio: torch.Tensor) -> None:
        """Set the action norm ``kind`` (one of :data:`ACTION_NORMS`) from the training split's actions and states."""
        if kind not in ACTION_NORMS:
            raise ValueError(f"unknown action_norm {kind!r}; allowed: {', '.join(ACTION_NORMS)}")
        if kind == "none":
            return
        self.set_action_relative(kind == "relative")
        target = actions - proprio if kind == "relative" else actions
        self.set_action_range(target.amin(0), target.amax(0))

    def target_action(self, action: torch.Tensor, proprio: torch.Tensor) -> torch.Tensor:
        """The network's training target for expert ``action`` taken at joint state ``proprio``: the normalised
        action, or the normalised offset ``action - proprio`` for relative actions."""
        if self.action_relative:
            action = action - proprio.to(action.dtype)
        return self.normalise_action(action)

    def normalise_action(self, action: torch.Tensor) -> torch.Tensor:
        """Actions in the robot's units -> the network's [-1, 1] (identity without an action norm)."""
        if self.action_scale is None:
            return action
        return (action - self.action_center) / self.action_scale

    def unnormalise_action(self, action: torch.Tensor) -> torch.Tensor:
        """The network's [-1, 1] -> actions in the robot's units (identity without an action norm)."""
        if self.action_scale is None:
            return action
        return action * self.action_scale + self.action_center

    def set_feature_stats(self, mean: Any, std: Any, token_mean: Any = None, token_std: Any = None) -> None:
        """Standardise the visual inputs per channel before the pooling, as proprioception is: the global feature
        with (``mean``, ``std``), the tokens with (``token_mean``, ``token_std``); stds floored at 1e-6."""

        def vec(v: Any) -> torch.Tensor:
            t = torch.as_tensor(v, dtype=torch.float32).reshape(-1)
            if t.shape != (self.pooling.in_features,) or not bool(torch.isfinite(t).all()):
                raise ValueError(f"Policy.set_feature_stats: need {self.pooling.in_features} finite values per "
                                 f"statistic, got shape {tuple(t.shape)}")
            return t.to(self.proprio_mean.device)

        self.feature_mean, self.feature_std = vec(mean), vec(std).clamp_min(1e-6)
        if token_mean is not None:
            self.token_mean, self.token_std = vec(token_mean), vec(token_std).clamp_min(1e-6)

    def set_proprio_stats(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Store the training split's proprio mean/std (std floored at 1e-6: constant dims stay finite)."""
        self.proprio_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.proprio_std.copy_(torch.as_tensor(std, dtype=torch.float32).clamp_min(1e-6))

    def forward(
        self,
        tokens: torch.Tensor | None,
        global_feat: torch.Tensor,
        proprio: torch.Tensor,
        return_attention: bool = False,
    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor | None]:
        """Action mean (B, action_dim) in [-1, 1]; with ``return_attention`` also (B, heads, L) or None.

        Args:
            tokens: (B, L, C) local tokens (float16 caches are cast to the model's dtype here), or None
                for the ``global`` pooling.
            global_feat: (B, C); proprio: (B, proprio_dim) raw (normalised inside).
        """
        dtype = self.proprio_mean.dtype
        if tokens is not None:
            tokens = tokens.to(dtype)
            if self.token_std is not None:
                tokens = (tokens - self.token_mean) / self.token_std
        global_feat = global_feat.to(dtype)
        if self.feature_std is not None:
            global_feat = (global_feat - self.feature_mean) / self.feature_std
        z = self.pooling(tokens, global_feat, return_attention=return_attention)  # (B, D)
        p = (proprio.to(dtype) - self.proprio_mean) / self.proprio_std
        mean = torch.tanh(self.mlp(torch.cat([z, p], dim=-1)))
        if return_attention:
            return mean, self.pooling.last_attention
        return mean

    @torch.no_grad()
    def act(
        self,
        tokens: torch.Tensor | None,
        global_feat: torch.Tensor,
        proprio: torch.Tensor,
        generator: torch.Generator | None = None,
        deterministic: bool = False,
    ) -> torch.Tensor:
        """Actions (B, action_dim): a truncated-Gaussian sample in [-1, 1]^k, or the mean if deterministic,
        mapped to the robot's units when an action norm is set (``unnormalise_action``), plus ``proprio`` for
        relative actions.

        ``generator`` is a CPU torch.Generator (the evaluation seeds it per rollout).
        """
        mean = self.forward(tokens, global_feat, proprio)
        if not deterministic:
            mean = truncated_normal(mean, self.action_std, -1.0, 1.0, generator=generator)
        action = self.unnormalise_action(mean)
        if self.action_relative:  # the offset from the present joint state
            action = action + proprio.to(action)
        return action

    def model_config(self) -> dict[str, Any]:
        """Plain dict that rebuilds this module's architecture (part of the checkpoint config)."""
        g = self.pooling.grid
        norm = {}
        if self.action_scale is not None:
            norm = {"action_center": [float(v) for v in self.action_center.tolist()],
                    "action_scale": [float(v) for v in self.action_scale.tolist()]}
        if self.action_relative:
            norm["action_relative"] = True
        if self.feature_std is not None:
            norm["feature_norm"] = {"mean": self.feature_mean.tolist(), "std": self.feature_std.tolist()}
            if self.token_std is not None:
                norm["feature_norm"].update(token_mean=self.token_mean.tolist(), token_std=self.token_std.tolist())
        return {
            "pooling": self.pooling.name,
            "pooling_kwargs": self.pooling.extra_kwargs(),
            "in_features": self.pooling.in_features,
            "grid": None if g is None else [int(g[0]), int(g[1])],
            "out_features": self.pooling.out_features,
            "proprio_dim": self.proprio_dim,
            "action_dim": self.action_dim,
            "hidden": list(self.hidden),
            "action_std": self.action_std,
            "proprio_mean": [float(v) for v in self.proprio_mean.tolist()],
            "proprio_std": [float(v) for v in self.proprio_std.tolist()],
            **norm,
        }


def _plain_config(v: Any, key: str = "config") -> Any:
    """Convert to the plain types ``weights_only`` loading accepts (str, int, float, bool, None, list, dict)."""
    if v is None or type(v) in (bool, int, float, str):
        return v
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        return float(v)
    if isinstance(v, str | os.PathLike):
        return str(v)
    if isinstance(v, np.ndarray):
        return _plain_config(v.tolist(), key)
    if isinstance(v, Mapping):
        return {str(k): _plain_config(x, f"{key}.{k}") for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain_config(x, f"{key}[{i}]") for i, x in enumerate(v)]
    raise TypeError(f"save_policy: {key} has a {type(v).__name__}; a checkpoint config holds plain values only")


def save_policy(path: str | os.PathLike, policy: Policy, config: Mapping[str, Any]) -> None:
    """Write ``{"state_dict", "config"}`` atomically; ``config`` (pvr, task, seed, feature attrs, ...)
    is merged with the architecture (``policy.model_config()``, which wins on conflicts).

    Everything is tensors and plain Python values, so ``torch.load(weights_only=True)`` reads it; the file's
    layout is :mod:`afa.io.checkpoint`.
    """
    cfg = _plain_config({**dict(config), **policy.model_config(), "format": CHECKPOINT_FORMAT})
    state = {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()}
    checkpoint_file.write_checkpoint(path, state, cfg)


def load_policy(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> tuple[Policy, dict[str, Any]]:
    """Rebuild a Policy (eval mode) from a checkpoint written by ``save_policy``; returns (policy, config)."""
    state, cfg = checkpoint_file.read_checkpoint(path, map_location=map_location)
    pooling = create_pooling(cfg["pooling"], cfg["in_features"], cfg["grid"], **cfg["pooling_kwargs"])
    policy = Policy(
        pooling,
        proprio_dim=cfg["proprio_dim"],
        action_dim=cfg["action_dim"],
        hidden=cfg["hidden"],
        action_std=cfg["action_std"],
    )
    if "action_scale" in cfg:
        policy.set_action_norm(cfg["action_center"], cfg["action_scale"])
    policy.set_action_relative(bool(cfg.get("action_relative", False)))
    if "feature_norm" in cfg:
        policy.set_feature_stats(*(cfg["feature_norm"].get(k) for k in ("mean", "std", "token_mean", "token_std")))
    policy.load_state_dict(state, strict=True)
    policy.to(map_location).eval()
    return policy, cfg


def check_features_match(config: Mapping[str, Any], pvr_name: str, embed_dim: int, grid: Sequence[int] | None,
                         random_init: bool | None = None, weights_sha256: str | None = None) -> None:
    """Raise ValueError if a PVR (name, C, grid, random_init, weights) is not the one the policy was trained on.

    ``config`` is a checkpoint config; its ``features_attrs`` are the feature cache's attrs at training.
    """
    fa = config.get("features_attrs", {})
    expected = {
        "pvr": config.get("pvr"),
        "embed_dim": config.get("in_features"),
        "grid": None if config.get("grid") is None else list(config["grid"]),
        "random_init": fa.get("random_init"),
        "weights_sha256": fa.get("weights_sha256"),
    }
    given = {
        "pvr": pvr_name,
        "embed_dim": int(embed_dim),
        "grid": None if grid is None else [int(v) for v in grid],
        "random_init": random_init,
        "weights_sha256": weights_sha256,
    }
    bad = [
        f"{k}: policy trained on {expected[k]!r}, given {given[k]!r}"
        for k in expected
        if given[k] not in (None, "") and expected[k] not in (None, "") and expected[k] != given[k]
    ]
    if bad:
        raise ValueError("the PVR does not match the policy's training features: " + "; ".join(bad))
