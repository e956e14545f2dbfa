"""The real-robot rules in the DAG: a real dataset entry plans its jobs; a bad entry stops before any job."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import entry

ROOT = Path(__file__).resolve().parents[2]


def _dry_run(tmp_path: Path, config: dict, *targets: str, run: bool = False) -> subprocess.CompletedProcess:
    cfg = tmp_path / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    mode = ["--cores", "2"] if run else ["-n", "--forceall"]
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), *mode,
         "--configfile", str(cfg), "--directory", str(tmp_path), *targets],
        cwd=ROOT, env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")),
        capture_output=True, text=True, timeout=1200 if run else 180,
    )


def _config(tiny_so101, **change) -> dict:
    return {"pvrs": ["random_vit_t16"], "poolings": ["global", "afa"], "seeds": [0, 1],
            "real_datasets": [entry(tiny_so101, **change)]}


def _jobs(stdout: str) -> dict[str, int]:
    out, table = {}, False
    for line in stdout.splitlines():
        if line.startswith("job ") and "count" in line:
            table = True
            continue
        if table:
            parts = line.split()
            if parts and parts[0] == "total":
                break
            if len(parts) == 2 and parts[1].isdigit():
                out[parts[0]] = int(parts[1])
    return out


def test_real_target_plans_import_features_training_and_offline_evaluation(tiny_so101, tmp_path):
    res = _dry_run(tmp_path, _config(tiny_so101), "real")
    assert res.returncode == 0, res.stderr[-3000:]
    jobs = _jobs(res.stdout)
    assert jobs == {"real_import": 3, "real_features": 3, "real_train": 2, "real_offline": 4, "real_table": 1,
                    "fig_attention_real": 1, "real": 1}, jobs
    assert "results/demos/tiny_so101-ood.h5" in res.stdout
    assert "results/real/random_vit_t16/afa/tiny_so101/test.csv" in res.stdout


def test_bad_real_entry_stops_before_any_job(tiny_so101, tmp_path):
    res = _dry_run(tmp_path, _config(tiny_so101, camera="observation.images.top"), "real")
    assert res.returncode != 0
    assert "camera 'observation.images.top' is not in the dataset" in res.stderr + res.stdout
    res = _dry_run(tmp_path, _config(tiny_so101, fps=30), "real")
    assert res.returncode != 0 and "recorded at 10 fps" in res.stderr + res.stdout


def test_lerobot_export_target(tmp_path):
    res = _dry_run(tmp_path, {"tasks": ["button-press-wall-v3"]}, "lerobot_datasets")
    assert res.returncode == 0, res.stderr[-3000:]
    assert _jobs(res.stdout).get("lerobot_export") == 1


def test_twin_and_kuka_targets_plan_the_shared_rules_over_both_worlds(tmp_path):
    """The six rules of workflow/rules/tabletop.smk once over {world}: each world's jobs and files."""
    config = {"pvrs": ["random_vit_t16"], "poolings": ["global", "afa"], "seeds": [0, 1], "twin": {"test_demos": 1}}
    res = _dry_run(tmp_path, config, "twin", "kuka")
    assert res.returncode == 0, res.stderr[-3000:]
    # record, import (twin: train + test, kuka: train), features (+ the twin's 2 scene files), one training job
    # per (world, pooling) for both seeds, one rollout CSV per (world, pooling, domain), one table each
    assert _jobs(res.stdout) == {"twin_record": 2, "twin_import": 3, "twin_features": 5, "twin_train": 4,
                                 "twin_eval": 8, "twin_table": 2, "twin_scenes": 2, "fig_attention_twin": 1,
                                 "fig_push_rollouts": 1, "twin": 1, "kuka": 1}, _jobs(res.stdout)
    for world, dataset, table in (("twin", "so101_twin", "table_real_world"), ("kuka", "kuka_push",
                                                                              "table_real_world_push")):
        assert f"results/{world}/{dataset}/meta/info.json" in res.stdout
        assert f"results/{world}/eval/random_vit_t16/afa/ood.csv" in res.stdout
        assert f"reports/{table}.md" in res.stdout


@pytest.mark.parametrize("world", ["twin", "kuka"])
def test_a_renamed_world_key_is_refused_naming_the_new_one(tmp_path, world):
    res = _dry_run(tmp_path, {"pvrs": ["random_vit_t16"], world: {"episodes": 3}}, world)
    assert res.returncode != 0
    assert f"{world}.episodes is now {world}.rollouts" in res.stderr + res.stdout


def test_config_real_yaml_is_valid_and_follows_the_paper():
    from afa.core.config import load_config
    from afa.robots.source import RealDataset

    cfg = load_config(ROOT / "config" / "real.yaml", ROOT / "workflow" / "schemas" / "config.schema.yaml")
    assert cfg["pvrs"] == ["dinov3"] and cfg["poolings"] == ["global", "afa"]
    entries = [RealDataset.from_dict(e) for e in cfg["real_datasets"]]  # splits disjoint, names valid
    pick = entries[0]
    assert len(pick.train_episodes) + len(pick.test_episodes) == 60  # the paper's 60 in-domain demos
    assert len(pick.ood_episodes) > 0


@pytest.mark.e2e
def test_real_target_runs_end_to_end(tiny_so101, tmp_path):
    """Every real-robot rule for real on the tiny dataset (74 s on 2 cores; 4 min when they are shared)."""
    config = {**_config(tiny_so101),
              "features": {"batch_size": 16, "device": "cpu"},
              "train": {"steps": 20, "batch_size": 16, "lr": 0.003, "warmup_steps": 5, "hidden": [32, 32],
                        "device": "cpu"},
              "lerobot": {"bootstrap_reps": 100, "attention_frames": 2}}
    res = _dry_run(tmp_path, config, "real", run=True)
    assert res.returncode == 0, (res.stdout[-3000:], res.stderr[-6000:])
    md = (tmp_path / "reports" / "table_real_offline.md").read_text()
    assert md.count("| random_vit_t16 |") == 4 and "Not a success rate" in md
    for name in ("fig_real_offline.pdf", "fig_attention_real.pdf"):
        assert (tmp_path / "reports" / name).read_bytes().startswith(b"%PDF")
    assert not list(tmp_path.rglob("*.tmp*"))
