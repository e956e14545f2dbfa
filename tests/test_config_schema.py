"""The config schema: defaults and descriptions everywhere, clear errors naming the bad key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from afa.config import ConfigError, load_config, load_schema, validate_config

ROOT = Path(__file__).resolve().parents[1]
SCHEMA_PATH = ROOT / "workflow" / "schemas" / "config.schema.yaml"


@pytest.fixture(scope="module")
def schema():
    return load_schema(SCHEMA_PATH)


@pytest.fixture()
def default_config():
    with open(ROOT / "config.yaml") as fh:
        return yaml.safe_load(fh)


def _walk(node, path=""):
    for key, sub in node.get("properties", {}).items():
        yield f"{path}{key}", sub
        if sub.get("type") == "object":
            yield from _walk(sub, f"{path}{key}.")


def test_every_key_has_default_and_description(schema):
    assert schema["additionalProperties"] is False
    keys = list(_walk(schema))
    assert len(keys) > 30
    for key, sub in keys:
        assert "default" in sub, f"{key} has no default"
        assert sub.get("description"), f"{key} has no description"
        if sub.get("type") == "object":
            assert sub.get("additionalProperties") is False, f"{key} accepts unknown keys"


@pytest.mark.parametrize("name", ["config.yaml", "config/paper.yaml"])
def test_shipped_configs_validate(name):
    cfg = load_config(ROOT / name, SCHEMA_PATH)
    assert cfg["train"]["batch_size"] == 128


def test_paper_grid_is_the_paper(schema):
    cfg = load_config(ROOT / "config" / "paper.yaml", SCHEMA_PATH)
    assert len(cfg["tasks"]) == 10 and len(cfg["pvrs"]) == 14 and len(cfg["seeds"]) == 5
    assert cfg["poolings"] == ["pvr", "ss", "tl", "afa"]
    assert cfg["demos"] == {"n_episodes": 25, "max_steps": 175, "max_tries_factor": 3}
    assert cfg["train"]["steps"] == 80_000


def test_defaults_are_filled(schema):
    cfg = validate_config({"tasks": ["drawer-open-v3"]}, schema)
    assert cfg["demos"]["n_episodes"] == 25
    assert cfg["render"]["shadows"] is True
    assert cfg["evaluate"]["domains"] == ["id", "lighting", "texture"]


def test_unknown_task_lists_valid_ones(schema, default_config):
    default_config["tasks"] = ["button-press-v2"]
    with pytest.raises(ConfigError) as err:
        validate_config(default_config, schema)
    msg = str(err.value)
    assert "'tasks.0'" in msg and "button-press-v2" in msg and "drawer-open-v3" in msg


def test_unknown_pvr_and_camera(schema, default_config):
    default_config["pvrs"] = ["dinov9"]
    default_config["camera"] = "sky"
    with pytest.raises(ConfigError) as err:
        validate_config(default_config, schema)
    msg = str(err.value)
    assert "'pvrs.0'" in msg and "dinov9" in msg and "dinov2" in msg
    assert "'camera'" in msg and "corner3" in msg


def test_negative_count_names_the_key(schema, default_config):
    default_config["demos"]["n_episodes"] = -1
    with pytest.raises(ConfigError, match=r"'demos\.n_episodes'.*minimum"):
        validate_config(default_config, schema)


def test_typo_key_names_the_key(schema, default_config):
    default_config["train"]["stpes"] = 10
    with pytest.raises(ConfigError, match=r"unknown config key\(s\) \['stpes'\] at 'train'"):
        validate_config(default_config, schema)
    del default_config["train"]["stpes"]
    default_config["taks"] = ["drawer-open-v3"]
    with pytest.raises(ConfigError, match=r"\['taks'\] at top level"):
        validate_config(default_config, schema)


def test_schema_enums_match_the_registries(schema):
    from afa.envs import CAMERAS, TASKS
    from afa.pooling import list_poolings
    from afa.pvr import list_pvrs

    props = schema["properties"]
    assert set(props["tasks"]["items"]["enum"]) == set(TASKS)
    assert set(props["camera"]["enum"]) == set(CAMERAS)
    assert set(props["pvrs"]["items"]["enum"]) == set(list_pvrs())
    assert set(props["poolings"]["items"]["enum"]) == set(list_poolings())
