"""Validation of the pipeline's configuration against workflow/schemas/config.schema.yaml.

The Snakefile calls :func:`validate_config` before any job starts, so that a typo'd key, an unknown
task or PVR, or a negative count is reported with the key that holds it and the allowed values.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

__all__ = ["ConfigError", "load_schema", "validate_config", "load_config"]


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the key and what is allowed."""


def load_schema(path: str | Path) -> dict[str, Any]:
    with open(path) as fh:
        return yaml.safe_load(fh)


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


def _fill_defaults(config: dict[str, Any], schema: dict[str, Any]) -> None:
    for key, sub in schema.get("properties", {}).items():
        if key not in config and "default" in sub:
            config[key] = copy.deepcopy(sub["default"])
        if isinstance(config.get(key), dict) and sub.get("type") == "object":
            _fill_defaults(config[key], sub)


def validate_config(config: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
    """Return a copy of ``config`` with defaults filled in, or raise :class:`ConfigError`.

    All violations are reported at once, each naming its key.
    """
    import jsonschema

    config = copy.deepcopy(dict(config))
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        lines = "\n  - ".join(_describe(e) for e in errors)
        raise ConfigError(f"invalid configuration:\n  - {lines}")
    _fill_defaults(config, schema)
    return config


def load_config(config_path: str | Path, schema_path: str | Path) -> dict[str, Any]:
    with open(config_path) as fh:
        raw = yaml.safe_load(fh) or {}
    return validate_config(raw, load_schema(schema_path))
