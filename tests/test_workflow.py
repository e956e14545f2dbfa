"""The Snakemake DAG: dry runs of both configs, bad configs stop before any job, a tiny real run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from dry_run import job_counts

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def _snakemake(*args: str, cwd: Path = ROOT, timeout: int = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run(
        [*SNAKEMAKE, "--snakefile", str(ROOT / "Snakefile"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_dry_run_default_config():
    res = _snakemake("-n", "--forceall")  # every job, even where results/ is already complete
    assert res.returncode == 0, res.stderr[-3000:]
    counts = job_counts(res.stdout)
    # 1 task, 1 PVR (the random-init control left the default run), 4 poolings, 2 seeds: one train and one
    # evaluate job per seed
    assert counts["demos"] == 1 and counts["features"] == 1 and counts["frame_features"] == 1
    # demos.n_val_episodes: 1 in the default run: one validation demos file and its features per PVR
    assert counts["demos_val"] == 1 and counts["features_val"] == 1
    assert counts["train"] == 8 and counts["evaluate"] == 8 and counts["masks"] == 1
    # attention is measured for the poolings that have one: global (the PVR's own) and afa (its query)
    assert counts["attention_metrics"] == 1 * 2 * 2
    assert counts["report"] == counts["analysis_report"] == counts["all"] == 1
    assert "sam2_iou" not in counts  # no SAM2 checkpoint configured


def test_dry_run_paper_grid_lists_the_full_grid():
    res = _snakemake("-n", "--forceall", "reports/fig_results.pdf", "--configfile", "config/paper.yaml")
    assert res.returncode == 0, res.stderr[-3000:]
    counts = job_counts(res.stdout)
    # 14 PVRs x 4 poolings x 10 tasks x 5 seeds policies, one train and one evaluate job per seed
    assert counts["evaluate"] == 14 * 4 * 10 * 5
    assert counts["train"] == 14 * 4 * 10 * 5
    assert counts["features"] == 14 * 10
    assert counts["demos"] == 10
    assert "demos_val" not in counts and "features_val" not in counts  # the paper: no validation demos
    out = res.stdout
    assert out.count("seed4/rollouts.csv") >= 14 * 4 * 10


def test_bad_config_stops_before_any_job():
    res = _snakemake("-n", "--config", "tasks=[box-open-v3]")
    assert res.returncode != 0
    out = res.stdout + res.stderr
    assert "box-open-v3" in out and "box-close-v3" in out


def test_unknown_pooling_or_pooling_argument_stops_before_any_job():
    # (with the default profile loaded, Snakemake prints the error on stdout)
    res = _snakemake("-n", "--config", "poolings=[maxpool]")
    out = res.stdout + res.stderr
    assert (
        res.returncode != 0
        and "'poolings': unknown pooling 'maxpool'" in out
        and "afa, global, ss, tl" in out
    )
    res = _snakemake("-n", "--config", "pooling_params={tl: {tokens: 8}}")
    out = res.stdout + res.stderr
    assert (
        res.returncode != 0
        and "pooling_params.tl: unknown argument(s) ['tokens']" in out
        and "num_tokens" in out
    )


@pytest.mark.e2e
def test_tiny_end_to_end_run(tiny_run):
    """Every rule of the DAG on a tiny config, for real (simulator, PVRs, training, evaluation): the
    session's shared tiny run (tests/conftest.py), which the SLURM tests compare with."""
    tmp_path, res = tiny_run
    assert res.returncode == 0, (res.stdout[-3000:], res.stderr[-6000:])
    for name in (
        "fig_results.pdf",
        "table_success.csv",
        "table_success.md",
        "table_pvrs.md",
        "fig_scenes.pdf",
        "textures.png",
        "fig_correlations.pdf",
        "fig_attention.pdf",
    ):
        path = tmp_path / "reports" / name
        assert path.is_file() and path.stat().st_size > 0, name
    assert (tmp_path / "reports" / "fig_results.pdf").read_bytes().startswith(b"%PDF")
    import pandas as pd

    table = pd.read_csv(tmp_path / "reports" / "table_success.csv")
    ctrl = table.set_index("pvr")["random_init"].groupby(level=0).first()
    assert bool(ctrl["random_vit_t16"]) and not bool(ctrl["efficientnet_lite0"])  # controls are flagged ...
    md = (tmp_path / "reports" / "table_success.md").read_text()
    success_md = md.split("\n## ")[0]  # the success table; the paired and average tables follow it
    assert (
        success_md.count("(random init)") == 4 + 1 and "EfficientNet-Lite0 (random init)" not in md
    )  # ... and labelled (the ViT's 4 poolings, and LeRobot's ACT with its backbone trained from scratch)
    # every evaluated family gets a column, All OOD pools them; the paired difference is there per PVR
    assert {"distractors", "all_ood"} <= set(table["domain"])
    assert "| Distractors |" in success_md and "| All OOD |" in success_md
    paired = pd.read_csv(tmp_path / "reports" / "table_success_paired.csv")
    assert set(paired["pvr"]) == {"efficientnet_lite0", "random_vit_t16"} and "ood" in set(paired["domain"])
    assert (tmp_path / "reports" / "table_success_averages.csv").is_file()
    # the raw per-run results: every rollout, and the success tables re-render from them byte for byte
    from afa.report.snapshot import SUCCESS_FILES, rerender

    runs = pd.read_csv(tmp_path / "reports" / "runs.csv", keep_default_na=False)
    assert runs["commit"].str.len().gt(0).all() and set(runs["pvr"]) >= {"efficientnet_lite0", "lerobot"}
    rerender(tmp_path / "reports", tmp_path / "rerendered")
    for name in SUCCESS_FILES.values():
        assert (tmp_path / "rerendered" / name).read_bytes() == (tmp_path / "reports" / name).read_bytes(), name
    metric_table = pd.read_csv(next((tmp_path / "results/analysis/metrics").rglob("*.csv")))
    assert "mass_distractors" in metric_table.columns
    # the study's four poolings, and LeRobot's ACT under its own pseudo-PVR
    assert set(table["pooling"]) == {"global", "ss", "tl", "afa", "act"}
    assert set(table.loc[table["pooling"] == "act", "pvr"]) == {"lerobot"}
    # trained on every demo, validated on the separate validation episode
    from afa.policy.model import load_policy

    _, cfg = load_policy(
        tmp_path / "results/policies/efficientnet_lite0/afa/button-press-wall-v3/seed0/policy.pt"
    )
    assert cfg["train_episodes"] == 2 and cfg["val_episodes"] == 1
    curve = pd.read_csv(
        tmp_path / "results/policies/efficientnet_lite0/afa/button-press-wall-v3/seed0/train_curve.csv"
    )
    assert curve["val_loss"].notna().all()
    corr = pd.read_csv(tmp_path / "reports" / "table_correlations.csv")
    assert corr["scope"].iloc[0] == "vit" and set(corr["scope"]) == {"vit", "all"}
    assert "efficientnet_lite0" not in ";".join(corr.loc[corr.scope == "vit", "pvrs"].dropna().astype(str))
    metrics = sorted(
        p.relative_to(tmp_path).as_posix() for p in (tmp_path / "results/analysis/metrics").rglob("*.csv")
    )
    assert len(metrics) == 2 * 2 * 2 and all(("/global/" in m) or ("/afa/" in m) for m in metrics)
    # nothing half-written is left behind
    leftovers = [p for p in tmp_path.rglob("*.tmp*")]
    assert not leftovers, leftovers


def test_sam2_without_checkpoint_stops_naming_the_file():
    res = _snakemake("-n", "--config", 'analysis={"mask_source": "sam2"}')
    assert res.returncode != 0
    assert "sam2.1_hiera_tiny.pt" in res.stdout + res.stderr
