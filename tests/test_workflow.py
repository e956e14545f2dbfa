"""The Snakemake DAG: dry runs of both configs, bad configs stop before any job, a tiny real run."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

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
    for rule in ("demos", "features", "train", "evaluate", "report", "attention_metrics"):
        assert rule in res.stdout


def test_dry_run_paper_grid_lists_the_full_grid():
    res = _snakemake("-n", "--forceall", "reports/fig_results.pdf", "--configfile", "config/paper.yaml")
    assert res.returncode == 0, res.stderr[-3000:]
    counts = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    # 14 PVRs x 4 poolings x 10 tasks x 5 seeds policies; the seeds of a (PVR, pooling, task) are trained
    # together in one job and evaluated together in one job (one output folder per seed)
    assert counts["evaluate"] == 14 * 4 * 10
    assert counts["train"] == 14 * 4 * 10
    assert counts["features"] == 14 * 10
    assert counts["demos"] == 10
    out = res.stdout
    assert out.count("seed4/rollouts.csv") >= 14 * 4 * 10


def test_bad_config_stops_before_any_job():
    res = _snakemake("-n", "--config", "tasks=[box-open-v3]")
    assert res.returncode != 0
    out = res.stdout + res.stderr
    assert "box-open-v3" in out and "box-close-v3" in out


@pytest.mark.e2e
def test_tiny_end_to_end_run(tmp_path):
    """Every rule of the DAG on a tiny config, for real (simulator, PVRs, training, evaluation)."""
    res = _snakemake(
        "--cores",
        "2",
        "--configfile",
        str(ROOT / "tests" / "config" / "tiny.yaml"),
        "--directory",
        str(tmp_path),
        timeout=1500,
    )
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
    table = (tmp_path / "reports" / "table_success.csv").read_text()
    assert "random init" in table or "True" in table  # the random-init control is labelled
    # nothing half-written is left behind
    leftovers = [p for p in tmp_path.rglob("*.tmp*")]
    assert not leftovers, leftovers
    shutil.rmtree(tmp_path / ".snakemake", ignore_errors=True)


def test_sam2_without_checkpoint_stops_naming_the_file():
    res = _snakemake("-n", "--config", 'analysis={"mask_source": "sam2"}')
    assert res.returncode != 0
    assert "sam2.1_hiera_tiny.pt" in res.stdout + res.stderr
