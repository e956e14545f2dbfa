"""The shipped run configs: the default run evaluates the new domain families, and the CPU study is sized
for the interval of the paired difference AFA minus raw PVR that its comment promises."""

import math
from pathlib import Path

import yaml

from afa.core.config import load_config
from afa.sim.metaworld.perturb import DOMAINS

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"
STUDY = ROOT / "config" / "cpu-study.yaml"


def test_default_run_evaluates_the_new_families():
    cfg = load_config(ROOT / "config.yaml", SCHEMA)
    domains = cfg["evaluate"]["domains"]
    assert {"id", "lighting", "texture", "distractors", "camera"} <= set(domains) <= set(DOMAINS)
    assert cfg["evaluate"]["n_rollouts"] >= 2  # pooled with the seeds, at least 4 rollouts a cell


def test_default_run_spends_its_minutes_on_the_real_pvr():
    """Issue 41: the default run has no random-init control (it stays in the CPU study), all four poolings."""
    cfg = load_config(ROOT / "config.yaml", SCHEMA)
    assert cfg["pvrs"] == ["efficientnet_lite0"] and cfg["poolings"] == ["global", "ss", "tl", "afa"]
    assert "random_vit_t16" in yaml.safe_load(STUDY.read_text())["pvrs"]


def test_tiny_config_stays_tiny():
    cfg = load_config(ROOT / "tests" / "config" / "tiny.yaml", SCHEMA)
    assert cfg["evaluate"]["max_steps"] <= 10 and cfg["evaluate"]["n_rollouts"] == 1


def test_cpu_study_grid():
    raw = yaml.safe_load(STUDY.read_text())
    assert raw["pvrs"][:3] == ["efficientnet_lite0", "efficientnet_lite1", "efficientnet_lite2"]
    assert "random_vit_t16" in raw["pvrs"] and raw["poolings"] == ["global", "ss", "tl", "afa"]
    assert {"lighting", "texture"} <= set(raw["evaluate"]["domains"])
    from afa.pvr import list_pvrs

    assert set(raw["pvrs"]) <= set(list_pvrs())
    cfg = load_config(STUDY, SCHEMA)
    assert cfg["train"]["steps"] >= 100


def test_cpu_study_interval_arithmetic():
    """The file's comment derives the expected 95% interval widths from its sizes: they match the sizes."""
    raw = yaml.safe_load(STUDY.read_text())
    runs = len(raw["tasks"]) * len(raw["seeds"])
    real = [p for p in raw["pvrs"] if not p.startswith("random_")]
    ood_rollouts = 2 * raw["evaluate"]["n_rollouts"]  # lighting + texture
    sd = math.sqrt(0.1**2 + 2 * 0.7 * 0.3 / ood_rollouts)  # the comment's assumptions: sigma_seed 0.1, p 0.7
    pooled = 2 * 1.96 * sd / math.sqrt(runs * len(real))
    per_pvr = 2 * 1.96 * sd / math.sqrt(runs)
    text = STUDY.read_text()
    assert f"{100 * pooled:.1f} points" in text and f"{100 * per_pvr:.0f} points" in text
    # the runs per PVR that a 20-point interval would need, as the comment states
    needed = sd**2 * (2 * 1.96 / 0.2) ** 2
    assert f"~ {round(needed)} runs per PVR" in text
