"""The pipeline's configuration: schema validation and the typed configs of the stages, torch-free.

``workflow/schemas/config.schema.yaml`` is the one source of truth for every key, its default, its type and
its bounds. The Snakefile validates the config against it before any job starts (a typo'd key, an unknown
task or PVR, a float where an integer belongs, or a negative count is reported with the key that holds it
and the allowed values), then builds the stage configs of this module once (:func:`build_configs`), so a
cross-field problem (warm-up longer than training, a batch larger than the data) also fails at start-up.

Each stage config (:class:`DemoConfig`, :class:`TrainConfig`, :class:`EvalConfig`, :class:`AnalysisConfig`,
:class:`ReportConfig`) is a frozen dataclass whose fields are exactly the keys of its schema section, and
whose ``__post_init__`` checks its values against that section: the bounds are written once, in the schema.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass, field, fields
from functools import cache
from pathlib import Path
from typing import Any, ClassVar

import yaml

__all__ = [
    "SCHEMA_PATH",
    "ConfigError",
    "load_schema",
    "schema",
    "validate_config",
    "load_config",
    "DemoConfig",
    "TrainConfig",
    "EvalConfig",
    "AnalysisConfig",
    "ReportConfig",
    "build_configs",
    "POOLING_ALIASES",
]

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "config.schema.yaml"

#: Old pooling names still accepted in configs, with the name that replaced them.
POOLING_ALIASES: dict[str, str] = {"pvr": "global"}


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the key and what is allowed."""


def load_schema(path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    with open(path) as fh:
        return yaml.safe_load(fh)


@cache
def schema() -> dict[str, Any]:
    """The project's config schema (cached)."""
    return load_schema(SCHEMA_PATH)


def _validator(sch: dict[str, Any]) -> Any:
    """A Draft 2020-12 validator whose ``integer`` excludes floats such as 2.0 (JSON Schema admits them)."""
    import jsonschema

    base = jsonschema.Draft202012Validator
    checker = base.TYPE_CHECKER.redefine(
        "integer", lambda _checker, v: isinstance(v, int) and not isinstance(v, bool)
    )
    return jsonschema.validators.extend(base, type_checker=checker)(sch)


def _key_path(error: Any) -> str:
    return ".".join(str(p) for p in error.absolute_path) or "<top level>"


def _describe(error: Any) -> str:
    """One line per error: the key, the offending value and what the schema allows."""
    key = _key_path(error)
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        where = "top level" if key == "<top level>" else f"'{key}'"
        return f"unknown config key(s) {extra} at {where}; allowed keys: {allowed}"
    if error.validator == "enum":
        return f"config key '{key}': {error.instance!r} is not valid; valid values: {list(error.validator_value)}"
    return f"config key '{key}': {error.message}"


def _fill_defaults(config: dict[str, Any], sch: dict[str, Any]) -> None:
    for key, sub in sch.get("properties", {}).items():
        if key not in config and "default" in sub:
            config[key] = copy.deepcopy(sub["default"])
        if isinstance(config.get(key), dict) and sub.get("type") == "object":
            _fill_defaults(config[key], sub)


def _parse_strings(value: Any, sch: dict[str, Any]) -> Any:
    """Values given as strings on the command line (``--config 'evaluate={n_rollouts: 2}'``, ``seeds=[0,1]``)
    parsed as YAML wherever the schema expects something other than a string."""
    types = sch.get("type")
    types = [types] if isinstance(types, str) else list(types or [])
    if isinstance(value, str) and types and "string" not in types:
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            return value
    if isinstance(value, dict):
        props = sch.get("properties", {})
        extra = sch.get("additionalProperties")
        return {k: _parse_strings(v, props.get(k, extra if isinstance(extra, dict) else {})) for k, v in value.items()}
    if isinstance(value, list) and isinstance(sch.get("items"), dict):
        return [_parse_strings(v, sch["items"]) for v in value]
    return value


def _rename_poolings(config: dict[str, Any]) -> None:
    """Old pooling names (``pvr``) mapped to their new names, with a deprecation warning."""
    poolings = config.get("poolings")
    if isinstance(poolings, list) and any(p in POOLING_ALIASES for p in poolings):
        old = [p for p in poolings if p in POOLING_ALIASES]
        warnings.warn(
            f"config key 'poolings': {old} renamed to {[POOLING_ALIASES[p] for p in old]} (the PVR's global "
            "feature is the pooling 'global'; tables still call it 'PVR'); update your config",
            DeprecationWarning,
            stacklevel=2,
        )
        config["poolings"] = [POOLING_ALIASES.get(p, p) for p in poolings]
    params = config.get("pooling_params")
    if isinstance(params, dict):
        for old, new in POOLING_ALIASES.items():
            if old in params:
                params.setdefault(new, params.pop(old))


def validate_config(config: dict[str, Any], sch: dict[str, Any] | None = None) -> dict[str, Any]:
    """Return a copy of ``config`` with defaults filled in, or raise :class:`ConfigError`.

    All violations are reported at once, each naming its key.
    """
    sch = schema() if sch is None else sch
    config = _parse_strings(copy.deepcopy(dict(config)), sch)
    _rename_poolings(config)
    errors = sorted(_validator(sch).iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        lines = "\n  - ".join(_describe(e) for e in errors)
        raise ConfigError(f"invalid configuration:\n  - {lines}")
    _fill_defaults(config, sch)
    return config


def load_config(config_path: str | Path, schema_path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    """Read a YAML config file and validate it; a YAML syntax error names the file and the line."""
    try:
        with open(config_path) as fh:
            raw = yaml.safe_load(fh) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{config_path}:{mark.line + 1}:{mark.column + 1}" if mark else str(config_path)
        raise ConfigError(f"{where}: not valid YAML: {getattr(exc, 'problem', exc)}") from None
    return validate_config(raw, load_schema(schema_path))


# ------------------------------------------------------------------------------------------ stage configs
def _plain(v: Any) -> Any:
    return [_plain(x) for x in v] if isinstance(v, tuple | list) else v


class _SchemaChecked:
    """Mixin: check the dataclass's fields against the schema section ``SECTION`` (its one source of bounds)."""

    SECTION: ClassVar[str]

    def _check_schema(self) -> None:
        sub = schema()["properties"][self.SECTION]
        values = {f.name: _plain(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]
        errors = sorted(_validator(sub).iter_errors(values), key=lambda e: list(map(str, e.absolute_path)))
        if errors:
            name = type(self).__name__
            raise ValueError("; ".join(f"{name}.{_key_path(e)}: {e.message}" for e in errors))


@dataclass(frozen=True)
class DemoConfig(_SchemaChecked):
    """How many demonstrations to collect (schema section ``demos``).

    Args:
        n_episodes: successful episodes to keep; training uses every one of them.
        max_steps: steps of every episode (episodes run their full length, success or not).
        max_tries_factor: give up after ``n * max_tries_factor`` tries (n: the episodes wanted).
        n_val_episodes: extra successful episodes on the "val" layouts (their own file) for the validation
            loss; 0: none (the paper).
    """

    SECTION: ClassVar[str] = "demos"
    n_episodes: int = 25
    max_steps: int = 175
    max_tries_factor: int = 3
    n_val_episodes: int = 0

    def __post_init__(self) -> None:
        self._check_schema()

    @property
    def max_tries(self) -> int:
        return self.n_episodes * self.max_tries_factor


@dataclass(frozen=True)
class TrainConfig(_SchemaChecked):
    """Policy training (schema section ``train``; the paper: batch 128, 80K steps, cosine with warm-up).

    Attributes:
        steps: optimiser steps. batch_size: frames per step and seed.
        lr: peak learning rate of Adam (the paper does not give it).
        schedule: "cosine" (decay to 0 at ``steps`` after the warm-up) or "constant" (``lr`` after it).
        warmup_steps: linear warm-up from lr/warmup_steps to lr.
        warmup_poolings: the poolings whose training is warmed up and scheduled (the others train at a
            constant ``lr``); "all" for every pooling.
        weight_decay: Adam's L2 penalty. hidden: MLP hidden widths. action_std: fixed Gaussian std.
        multi_seed: train every seed of a (PVR, pooling, task) in one job.
        eval_every: steps between rows of the training curve.
        device: "auto", "cpu", "cuda" or "cuda:<n>" (``auto`` is resolved in the job).
        feature_norm: standardise the visual inputs per channel with the training split's statistics
            (``Policy.set_feature_stats``), as proprioception always is (off: the paper's recipe).
    """

    SECTION: ClassVar[str] = "train"
    steps: int = 80_000
    batch_size: int = 128
    lr: float = 1e-4
    schedule: str = "cosine"
    warmup_steps: int = 1000
    warmup_poolings: tuple[str, ...] = ("all",)
    weight_decay: float = 0.0
    hidden: tuple[int, ...] = (256, 256, 256)
    action_std: float = 0.1
    multi_seed: bool = True
    eval_every: int = 1000
    device: str = "auto"
    feature_norm: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.hidden, tuple):
            object.__setattr__(self, "hidden", tuple(self.hidden) if isinstance(self.hidden, list) else self.hidden)
        if isinstance(self.warmup_poolings, str | list):
            wp = (self.warmup_poolings,) if isinstance(self.warmup_poolings, str) else tuple(self.warmup_poolings)
            object.__setattr__(self, "warmup_poolings", wp)
        for name in ("lr", "weight_decay", "action_std"):
            v = getattr(self, name)
            if isinstance(v, int | float) and not isinstance(v, bool) and not math.isfinite(v):
                raise ValueError(f"TrainConfig.{name}: {v!r} is not a finite number")
        self._check_schema()
        if self.warmup_steps > self.steps:
            raise ValueError(
                f"TrainConfig.warmup_steps: {self.warmup_steps} is more than steps ({self.steps}); "
                "set train.warmup_steps <= train.steps"
            )
        if "all" in self.warmup_poolings and len(self.warmup_poolings) > 1:
            raise ValueError(f"TrainConfig.warmup_poolings: {list(self.warmup_poolings)} mixes 'all' with names; "
                             "give either [all] or a list of pooling names")  # fmt: skip

    def scheduled(self, pooling: str) -> bool:
        """Whether ``pooling`` trains with the warm-up and ``schedule`` (else at a constant ``lr``)."""
        return "all" in self.warmup_poolings or pooling in self.warmup_poolings


@dataclass(frozen=True)
class EvalConfig(_SchemaChecked):
    """Closed-loop evaluation (schema section ``evaluate``).

    Args:
        domains: evaluation domains (``afa.sim.metaworld.perturb.DOMAINS``).
        n_rollouts: rollouts per domain (rollout i of seed s uses eval layout eval_layout_index(s, i) and the scene of (domain, task, s, i)).
        max_steps: step budget per rollout (MetaWorld allows at most 500).
        n_envs: environments stepped in lockstep; changes no number on the CPU (one forward per environment).
        deterministic: act with the policy's mean instead of sampling.
        max_failed_fraction: the job fails if more than this fraction of rollouts raise in the simulator.
        device: ``auto``, ``cpu``, ``cuda`` or ``cuda:N`` for the PVR and policy.
    """

    SECTION: ClassVar[str] = "evaluate"
    domains: tuple[str, ...] = ("id", "lighting", "texture")
    n_rollouts: int = 25
    max_steps: int = 175
    n_envs: int = 8
    deterministic: bool = False
    max_failed_fraction: float = 0.1
    device: str = "auto"

    def __post_init__(self) -> None:
        domains = (self.domains,) if isinstance(self.domains, str) else tuple(self.domains)
        object.__setattr__(self, "domains", domains)
        self._check_schema()

    def resolved_device(self) -> str:
        from afa.core.utils import resolve_device

        return resolve_device(self.device)


@dataclass(frozen=True)
class AnalysisConfig(_SchemaChecked):
    """Attention analysis (schema section ``analysis``): masks, metrics on the analysis frames, correlations."""

    SECTION: ClassVar[str] = "analysis"
    mask_source: str = "simulator"
    sam2_checkpoint: str | None = None
    frames_per_domain: int = 16
    n_rollouts: int | None = None
    max_steps: int = 150
    bootstrap_reps: int = 2000

    def __post_init__(self) -> None:
        self._check_schema()


@dataclass(frozen=True)
class ReportConfig(_SchemaChecked):
    """Success tables and figures (schema section ``report``)."""

    SECTION: ClassVar[str] = "report"
    bootstrap_reps: int = 2000

    def __post_init__(self) -> None:
        self._check_schema()


STAGE_CONFIGS: dict[str, type] = {
    "demos": DemoConfig,
    "train": TrainConfig,
    "evaluate": EvalConfig,
    "analysis": AnalysisConfig,
    "report": ReportConfig,
}


@dataclass(frozen=True)
class Configs:
    """Every stage config of one validated config, built once at start-up."""

    demos: DemoConfig
    train: TrainConfig
    evaluate: EvalConfig
    analysis: AnalysisConfig
    report: ReportConfig
    warnings: tuple[str, ...] = field(default=())


def build_configs(config: dict[str, Any]) -> Configs:
    """The typed stage configs of a validated config, plus cross-field checks; raises :class:`ConfigError`.

    Errors: a dataclass refusing a value; ``train.batch_size`` above the demonstration frames of a task;
    ``train.warmup_poolings`` naming a pooling the run does not train.
    Warnings (returned): too few texture-domain rollouts to show every one of the 30 textures.
    """
    built: dict[str, Any] = {}
    problems: list[str] = []
    for key, cls in STAGE_CONFIGS.items():
        try:
            built[key] = cls(**config.get(key, {}))
        except (TypeError, ValueError) as exc:
            problems.append(f"config key '{key}': {exc}")
    if problems:
        raise ConfigError("invalid configuration:\n  - " + "\n  - ".join(problems))
    notes: list[str] = []
    d, t, e = built["demos"], built["train"], built["evaluate"]
    frames = d.n_episodes * d.max_steps
    if t.batch_size > frames:
        raise ConfigError(
            f"invalid configuration:\n  - config key 'train.batch_size': {t.batch_size} is more than the "
            f"{frames} demonstration frames of a task (demos.n_episodes x demos.max_steps); lower it"
        )
    unknown = [p for p in t.warmup_poolings if p != "all" and p not in config.get("poolings", [])]
    if unknown:
        raise ConfigError(
            f"invalid configuration:\n  - config key 'train.warmup_poolings': {unknown} are not in poolings "
            f"({config.get('poolings', [])}); name poolings of the run, or [all]"
        )
    n_tex = e.n_rollouts * len(config.get("seeds", [0]))
    if "texture" in e.domains and n_tex < 30:
        notes.append(
            f"evaluate.n_rollouts x seeds = {n_tex} texture rollouts per (PVR, pooling, task): fewer than the 30 "
            "textures, so some textures are never seen"
        )
    return Configs(**built, warnings=tuple(notes))
