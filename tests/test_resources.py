"""Job resources (workflow/rules/resources.smk): computed from the config, capped by config cluster.max_*."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _dry_run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "-n", "--forceall", *args],
        cwd=ROOT, capture_output=True, text=True, timeout=300, env=dict(os.environ, MUJOCO_GL="egl"),
    )  # fmt: skip


def _resources(stdout: str) -> list[tuple[str, dict[str, str]]]:
    """(rule, resources) of every job of a dry run."""
    jobs, rule = [], None
    for line in stdout.splitlines():
        m = re.match(r"rule (\w+):", line)
        if m:
            rule = m.group(1)
        m = re.match(r"\s+resources: (.*)", line)
        if m and rule:
            jobs.append((rule, dict(kv.split("=", 1) for kv in m.group(1).split(", "))))
    return jobs


def test_every_cluster_request_is_capped_to_the_node():
    res = _dry_run("--config", "cluster={max_cpus: 1, max_mem_mb: 1500, max_runtime: 7}")
    assert res.returncode == 0, res.stderr[-3000:]
    cluster_jobs = [(rule, r) for rule, r in _resources(res.stdout) if "slurm_partition" in r]
    assert {rule for rule, _ in cluster_jobs} >= {
        "demos",
        "features",
        "train",
        "evaluate",
        "attention_metrics",
    }
    for rule, r in cluster_jobs:
        assert int(r["mem_mb"]) <= 1500 and int(r["runtime"]) <= 7 and int(r["cpus_per_task"]) <= 1, (rule, r)
        # a GPU job is on the GPU partition; the attention metrics ask for no GPU but share the `assess`
        # group (and so its partition) with the evaluations; every other job is on the CPU partition
        on_gpu_partition = "gpu" in r or rule == "attention_metrics"
        assert r["slurm_partition"] == ("gpu" if on_gpu_partition else "cpu"), (rule, r)
        if rule == "attention_metrics":
            assert "gpu" not in r, (rule, r)


def test_requests_follow_the_config(tmp_path):
    (tmp_path / "one.yaml").write_text("seeds: [0]\ntrain: {steps: 4000}\n")
    (tmp_path / "five.yaml").write_text("seeds: [0]\ntrain: {steps: 20000}\n")
    one = _dry_run("--configfile", str(tmp_path / "one.yaml"))
    five = _dry_run("--configfile", str(tmp_path / "five.yaml"))
    assert one.returncode == 0 and five.returncode == 0, (one.stderr[-2000:], five.stderr[-2000:])

    def train(stdout):
        return {int(r["runtime"]) for rule, r in _resources(stdout) if rule == "train"}

    # a job trains one seed; 5x the steps ask for about 5x the minutes (5 + seconds / 60 minutes)
    assert min(train(five.stdout)) > 4 * min(train(one.stdout)) - 25, (train(one.stdout), train(five.stdout))
    partitions = _dry_run("--config", "cluster={cpu_partition: short, gpu_partition: a100}")
    assert partitions.returncode == 0, partitions.stderr[-2000:]
    used = {
        (rule, r["slurm_partition"]) for rule, r in _resources(partitions.stdout) if "slurm_partition" in r
    }
    assert ("train", "a100") in used and ("demos", "short") in used, used


def test_a_bad_cap_stops_naming_the_key():
    res = _dry_run("--config", "cluster={max_cpus: 0}")
    assert res.returncode != 0
    assert "cluster.max_cpus" in res.stdout + res.stderr
