"""tools/cpu_account.py: a Python process's CPU time is recorded when it exits and counted by its kind."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "cpu_account.py"

SPIN = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.6: pass"


def test_a_child_process_cpu_is_counted_as_its_kind(tmp_path):
    script = tmp_path / "tmpabc123.train.py"  # named like Snakemake's copy of a workflow script
    script.write_text(SPIN)
    res = subprocess.run(
        [sys.executable, str(TOOL), "--", sys.executable, "-c",
         f"import subprocess, sys\n{SPIN}\nsubprocess.run([sys.executable, {str(script)!r}], check=True)"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    jobs = re.search(r"workflow jobs: 1 processes, (\d+) CPU-s", res.stdout)
    other = re.search(r"other Python processes: 1 processes, (\d+) CPU-s", res.stdout)
    assert jobs and other, res.stdout
    assert int(jobs.group(1)) >= 1 and int(other.group(1)) >= 1, res.stdout  # each spun 0.6 CPU-s
    busy = float(re.search(r"busy (\d+) CPU-s", res.stdout).group(1))
    assert busy >= 1, res.stdout  # the machine's count includes both spins (0.6 s each, whole seconds shown)


def test_the_command_exit_status_is_passed_on():
    res = subprocess.run([sys.executable, str(TOOL), "--", sys.executable, "-c", "raise SystemExit(3)"],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert res.returncode == 3


def test_the_first_command_profile_sums_a_run_per_stage(tmp_path):
    """bench/bench_first_command.py: per stage, the jobs' CPU from the process record, the loop from the logs."""
    run = tmp_path / "run"
    head = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
    for rel, secs in [("train/p/afa/t/seed0.tsv", 10.0), ("train/p/afa/t/seed1.tsv", 12.0),
                      ("evaluate/p/afa/t/seed0.tsv", 20.0), ("analysis/features/p/t.tsv", 3.0)]:  # fmt: skip
        (run / "benchmarks" / rel).parent.mkdir(parents=True, exist_ok=True)
        (run / "benchmarks" / rel).write_text(head + f"{secs}\t0:00:10\t1\t1\t1\t1\t0\t0\t50\t{secs / 2}\n")
    for seed, fit in [(0, 8.0), (1, 9.5)]:
        log = run / "logs" / "train" / "p" / "afa" / "t" / f"seed{seed}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(f'x INFO afa.policy.train: pooling afa: seconds per phase: {{"load": 0.5, "fit": {fit}, "write": 0.2}}\n')
    log = run / "logs" / "evaluate" / "p" / "afa" / "t" / "seed0.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text('x: 10 rollouts, 500 env-steps in 15.0 s (33.3 steps/s); seconds per component: {"make_envs": 1.0, '
                   '"reset": 2.0, "env_step": 4.0, "pvr": 6.0, "policy": 0.5, "sample": 0.1}\n')  # fmt: skip
    record = tmp_path / "processes.tsv"
    record.write_text("11.00\tsnakemake\ttmpa1.train.py\n12.50\tsnakemake\ttmpb2.train.py\n"
                      "19.00\tsnakemake\ttmpc3.evaluate.py\n2.75\tsnakemake\ttmpd4.features.py\n3.00\tsnakemake\tsnakemake\n")  # fmt: skip
    res = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_first_command.py"), str(run), "--processes",
                          str(record), "--repeats", "1"], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    rows = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")[2:-1]] for r in res.stdout.splitlines()
            if r.startswith("| ") and not r.startswith("| stage")}  # fmt: skip
    assert rows["train"][:3] == ["2", "22", "24"]  # 2 jobs, 10 + 12 wall-s, 11 + 12.5 CPU-s from the record
    assert rows["train"][4:6] == ["1", "18"]  # load 0.5 + 0.5, fit 8 + 9.5 (rounded)
    assert rows["evaluate"][:3] == ["1", "20", "19"] and rows["evaluate"][5:8] == ["15", "7", "6"]
    assert rows["features"][:3] == ["1", "3", "3"]
    assert rows["**all jobs**"][2] == "**45**"  # 11 + 12.5 + 19 + 2.75: the jobs only, not Snakemake's 3


def test_seed_workers_count_with_their_training_job():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from cpu_account import kind
    finally:
        sys.path.remove(str(ROOT / "tools"))
    assert kind("parallel_seeds.py") == "workflow jobs"  # python -m afa.policy.parallel_seeds (its argv[0])
    assert kind("tmpab12cd.train.py") == "workflow jobs" and kind("pytest") == "other Python processes"
