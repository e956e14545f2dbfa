"""Where a command's CPU time goes, on the whole machine: runs the command with every Python process it starts
accounted (tools/cpu_account/sitecustomize.py), and prints the machine's busy CPU-seconds over the run
(/proc/stat), the least wall time those allow on this machine's cores, and the CPU-seconds by kind of process.

    .venv/bin/python tools/cpu_account.py --imports -- .venv/bin/python -m pytest -q

Run it on an idle machine: everything the machine does during the run is counted.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent / "cpu_account"


def busy_jiffies() -> tuple[int, int]:
    """(busy, total) jiffies of all CPUs since boot: busy is all but idle and iowait."""
    fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]]
    user, nice, system, idle, iowait, irq, softirq, steal = fields
    return user + nice + system + irq + softirq + steal, sum(fields)


def kind(what: str) -> str:
    """A workflow job runs a copy of its script (Snakemake's tmpXXXX.<script>.py); Snakemake's own processes
    run its package; a training job's seed workers (``python -m afa.policy.parallel_seeds``) are part of their
    job; everything else is the command itself (pytest's workers, the tests' small processes)."""
    if what.startswith("tmp") and what.endswith(".py") and what.count(".") >= 2:
        return "workflow jobs"
    if what == "parallel_seeds.py":
        return "workflow jobs"
    if what == "snakemake":
        return "Snakemake's own processes"
    return "other Python processes"


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--imports",
        action="store_true",
        help="also measure what the workflow jobs spent importing: each set of heavy modules a job "
        "had imported, imported alone in a fresh process once (after the run)",
    )
    parser.add_argument("command", nargs="+", help="the command to account, after --")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        record = Path(tmp) / "processes.tsv"
        env = dict(os.environ, AFA_CPU_ACCOUNT=str(record))
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(HERE), env.get("PYTHONPATH", "")) if p)
        (busy0, total0), t0 = busy_jiffies(), time.monotonic()
        rc = subprocess.call(args.command, env=env)
        (busy1, total1), wall = busy_jiffies(), time.monotonic() - t0
        rows = [line.split("\t") for line in record.read_text().splitlines()] if record.exists() else []
    hz, cores = os.sysconf("SC_CLK_TCK"), os.cpu_count() or 1
    busy = (busy1 - busy0) / hz
    print(f"wall {wall:.0f} s; the machine's {cores} cores busy {busy:.0f} CPU-s, "
          f"{100 * (busy1 - busy0) / max(total1 - total0, 1):.1f}% of their time; "
          f"at full use that needs {busy / cores:.0f} s")  # fmt: skip
    by_kind: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0])
    for cpu, _heavy, what in rows:
        entry = by_kind[kind(what)]
        entry[0] += 1
        entry[1] += float(cpu)
    accounted = 0.0
    for name, (n, cpu) in sorted(by_kind.items(), key=lambda kv: -kv[1][1]):
        print(f"  {name}: {n:.0f} processes, {cpu:.0f} CPU-s")
        accounted += cpu
    print(
        f"  the rest (processes that are not Python or were killed, the kernel): {busy - accounted:.0f} CPU-s"
    )
    if args.imports:
        jobs = [(heavy, float(cpu)) for cpu, heavy, what in rows if kind(what) == "workflow jobs"]
        cost = {heavy: import_cpu(heavy) for heavy in {h for h, _ in jobs}}
        spent = sum(min(cost[heavy], cpu) for heavy, cpu in jobs)
        print(
            f"  of the workflow jobs' {sum(c for _, c in jobs):.0f} CPU-s, ~{spent:.0f} were their imports:"
        )
        for heavy, cpu in sorted(cost.items(), key=lambda kv: -kv[1]):
            print(f"    {cpu:5.1f} CPU-s  import {heavy.replace('+', ', ') or '(nothing heavy)'}")
    return rc


def import_cpu(heavy: str) -> float:
    """CPU-seconds (user + sys) of a fresh Python process that imports these modules and exits."""
    mods = [m for m in heavy.split("+") if m]
    code = "import " + ", ".join(mods) if mods else "pass"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", code], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


if __name__ == "__main__":
    sys.exit(main())
