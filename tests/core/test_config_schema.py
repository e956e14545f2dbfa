"""The config schema: defaults and descriptions everywhere, clear errors naming the bad key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from afa.core.config import ConfigError, build_configs, load_config, load_schema, validate_config

ROOT = Path(__file__).resolve().parents[2]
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
        if sub.get("type") == "object" and not key.startswith(("pooling_params", "baselines.act", "baselines.diffusion")):
            # a pooling's entry holds its constructor's arguments: checked against the constructor instead; a
            # baseline's, LeRobot's policy config fields: checked against that config class (afa.baselines)
            assert sub.get("additionalProperties") is False, f"{key} accepts unknown keys"


@pytest.mark.parametrize("name", ["config.yaml", "config/paper.yaml"])
def test_shipped_configs_validate(name):
    cfg = load_config(ROOT / name, SCHEMA_PATH)
    assert cfg["train"]["batch_size"] == 128


def test_paper_grid_is_the_paper(schema):
    cfg = load_config(ROOT / "config" / "paper.yaml", SCHEMA_PATH)
    assert len(cfg["tasks"]) == 10 and len(cfg["pvrs"]) == 14 and len(cfg["seeds"]) == 5
    assert cfg["poolings"] == ["global", "ss", "tl", "afa"]
    assert cfg["demos"] == {"n_episodes": 25, "max_steps": 175, "max_tries_factor": 3, "n_val_episodes": 0}
    assert cfg["train"]["steps"] == 80_000 and cfg["train"]["batch_size"] == 128
    assert cfg["train"]["schedule"] == "cosine" and cfg["train"]["warmup_steps"] > 0


# Protocol values the paper gives in passing or not at all: each is a key, and its description gives a reason.
PROTOCOL_KEYS = [("camera",), ("image_size",), ("evaluate", "max_steps"), ("evaluate", "n_rollouts"),
                 ("train", "lr"), ("train", "steps"), ("train", "schedule"), ("train", "warmup_steps"),
                 ("train", "warmup_poolings"), ("train", "hidden"), ("train", "action_std"),
                 ("train", "weight_decay"), ("demos", "n_val_episodes"), ("pooling_params", "ss"),
                 ("pooling_params", "tl"), ("pooling_params", "afa")]  # fmt: skip


@pytest.mark.parametrize("path", PROTOCOL_KEYS, ids=".".join)
def test_protocol_keys_say_why(schema, path):
    node = schema
    for key in path:
        node = node["properties"][key]
    text = node["description"].lower()
    assert "paper" in text, f"{'.'.join(path)}: the description must say what the paper gives"
    assert any(w in text for w in ("chosen", "as the", "default", "same", "so that", "matches", ":", "(")), path
    paper = load_config(ROOT / "config" / "paper.yaml", SCHEMA_PATH)
    value = paper
    for key in path:
        value = value[key]
    assert value is not None


def test_paper_grid_sets_the_pooling_hyper_parameters(schema):
    params = load_config(ROOT / "config" / "paper.yaml", SCHEMA_PATH)["pooling_params"]
    assert params["ss"] == {"keypoints": 32, "temperature": 1.0, "learnable_temperature": False}
    assert params["tl"] == {"num_tokens": 8, "conv_layers": 4, "out_dim": None}
    assert params["afa"] == {"head_dim": 64}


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
    from afa.policy.pooling import list_poolings
    from afa.pvr import list_pvrs
    from afa.sim.metaworld import CAMERAS, TASKS

    props = schema["properties"]
    assert set(props["tasks"]["items"]["enum"]) == set(TASKS)
    assert set(props["camera"]["enum"]) == set(CAMERAS)
    assert set(props["pvrs"]["items"]["enum"]) == set(list_pvrs())
    # poolings are checked against the registry at start-up (a new pooling needs no schema edit)
    assert "enum" not in props["poolings"]["items"] and set(props["poolings"]["default"]) <= set(list_poolings())


# -- typed configs: the schema is the one source of bounds -----------------------------------------------
STAGES = {"demos": "DemoConfig", "train": "TrainConfig", "evaluate": "EvalConfig", "analysis": "AnalysisConfig",
          "report": "ReportConfig"}


@pytest.mark.parametrize("section", sorted(STAGES))
def test_stage_config_fields_are_the_schema_keys(schema, section):
    import dataclasses

    import afa.core.config as C

    cls = getattr(C, STAGES[section])
    fields = {f.name for f in dataclasses.fields(cls)}
    assert fields == set(schema["properties"][section]["properties"]), section
    # the dataclass defaults are the schema defaults
    built = cls()
    for name, sub in schema["properties"][section]["properties"].items():
        got = getattr(built, name)
        assert (list(got) if isinstance(got, tuple) else got) == sub["default"], f"{section}.{name}"


def _bounds(schema):
    """(section, key, a value just outside each numeric bound) for every bounded integer/number key."""
    for section in STAGES:
        for key, sub in schema["properties"][section]["properties"].items():
            for bound, delta in (("minimum", -1), ("maximum", 1), ("exclusiveMinimum", 0), ("exclusiveMaximum", 0)):
                if bound in sub and sub.get("type") in ("integer", "number", ["integer", "null"]):
                    yield section, key, sub[bound] + delta, None if "exclusive" in bound else sub[bound]


@pytest.mark.parametrize("section,key,outside,inside", list(_bounds(__import__("afa.core.config").core.config.schema())))
def test_every_schema_bound_is_the_dataclass_bound(section, key, outside, inside):
    import afa.core.config as C

    cls = getattr(C, STAGES[section])
    other = {"warmup_steps": 0} if section == "train" and key != "warmup_steps" else {}
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{key}"):
        cls(**{key: outside}, **other)
    if inside is not None:
        cls(**{key: inside}, **other)  # the bound itself is accepted


def test_env_image_size_bounds_are_the_schema_bounds(schema):
    from afa.sim.metaworld import EnvConfig

    sub = schema["properties"]["image_size"]
    EnvConfig("drawer-open-v3", image_size=sub["minimum"])
    EnvConfig("drawer-open-v3", image_size=sub["maximum"])
    for bad in (sub["minimum"] - 1, sub["maximum"] + 1):
        with pytest.raises(ValueError, match="image_size"):
            EnvConfig("drawer-open-v3", image_size=bad)


def test_float_where_an_integer_belongs_is_refused(schema, default_config):
    default_config["demos"]["n_episodes"] = 2.0
    with pytest.raises(ConfigError, match=r"'demos\.n_episodes'.*integer"):
        validate_config(default_config, schema)


def test_command_line_strings_are_parsed_as_yaml(schema, default_config):
    # what `snakemake --config 'evaluate={n_rollouts: 2}' seeds=[0,1,2]` hands over
    default_config["evaluate"] = "{n_rollouts: 2}"
    default_config["seeds"] = "[0,1,2]"
    cfg = validate_config(default_config, schema)
    assert cfg["evaluate"]["n_rollouts"] == 2 and cfg["evaluate"]["max_steps"] == 175 and cfg["seeds"] == [0, 1, 2]


def test_cross_field_checks_fail_at_start_up(schema, default_config):
    from afa.core.config import build_configs

    cfg = validate_config(default_config, schema)
    cfg["train"] = dict(cfg["train"], steps=10, warmup_steps=50)
    with pytest.raises(ConfigError, match="warmup_steps: 50 is more than steps"):
        build_configs(cfg)
    cfg = validate_config(default_config, schema)
    cfg["demos"] = dict(cfg["demos"], n_episodes=1, max_steps=10)
    with pytest.raises(ConfigError, match="train.batch_size"):
        build_configs(cfg)


def test_old_pooling_name_is_accepted_with_a_deprecation(schema, default_config):
    default_config["poolings"] = ["pvr", "afa"]
    with pytest.warns(DeprecationWarning, match="'global'"):
        cfg = validate_config(default_config, schema)
    assert cfg["poolings"] == ["global", "afa"]


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tasks: [drawer-open-v3\nseeds: [0]\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml:\d+:\d+: not valid YAML"):
        load_config(bad, SCHEMA_PATH)


def test_pooling_params_are_the_constructor_arguments():
    from afa.policy.pooling import check_params

    check_params("tl", {"num_tokens": 8})
    with pytest.raises(ValueError, match=r"pooling_params.tl: unknown argument\(s\) \['tokens'\].*num_tokens"):
        check_params("tl", {"tokens": 8})


def test_warmup_poolings_must_be_poolings_of_the_run(default_config):
    cfg = validate_config(dict(default_config, train=dict(default_config.get("train", {}), warmup_poolings=["afa"])))
    assert build_configs(cfg).train.scheduled("afa") and not build_configs(cfg).train.scheduled("ss")
    bad = validate_config(dict(default_config, train=dict(default_config.get("train", {}), warmup_poolings=["attn"])))
    with pytest.raises(ConfigError, match="warmup_poolings.*attn"):
        build_configs(bad)
