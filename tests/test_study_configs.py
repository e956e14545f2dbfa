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


def test_cpu_study_is_sized_from_its_own_variance():
    """Issue 42: >= 3 tasks x MIN_SEEDS seeds, and the header's detectable differences are those that
    tools/size_study.py computes from the last study's intervals (docs/cpu-study), design by design."""
    import re
    import sys

    import numpy as np

    from afa.core import power
    from afa.core.stats import MIN_SEEDS

    raw = yaml.safe_load(STUDY.read_text())
    assert len(raw["tasks"]) >= 3 and len(raw["seeds"]) >= MIN_SEEDS
    assert {"id", "lighting", "texture", "distractors", "camera"} <= set(raw["evaluate"]["domains"])
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from size_study import run_sds
    finally:
        sys.path.remove(str(ROOT / "tools"))
    sds = run_sds(ROOT / "docs" / "cpu-study")["sd"].to_numpy()
    med, top = float(np.median(sds)), float(np.max(sds))
    text = STUDY.read_text()
    assert f"median {100 * med:.1f}, largest {100 * top:.1f} points" in text
    rows = re.findall(r"^#\s+(\d) x (\d)\s.*?([\d.]+) / ([\d.]+)\s+([\d.]+) \.\. ([\d.]+)\s+([\d.]+)$", text, re.M)
    assert len(rows) == 3 and (str(len(raw["tasks"])), str(len(raw["seeds"]))) in [r[:2] for r in rows]
    for t, s, per_med, per_top, mean_lo, mean_hi, half in rows:
        n = int(t) * int(s)
        mdd = power.min_detectable_difference
        assert per_med == f"{100 * mdd(med, n):.1f}" == mean_hi and per_top == f"{100 * mdd(top, n):.1f}"
        assert mean_lo == f"{100 * mdd(med / math.sqrt(3), n):.1f}"
        assert half == f"{100 * power.interval_halfwidth(med, n):.1f}"
