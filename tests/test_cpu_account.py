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
