"""Profile of the README's first command (config.yaml end to end): where each stage's CPU-seconds go.

Reads a finished run (its ``benchmarks/`` and ``logs/``) and measures, in fresh processes on this machine, what
every job pays before its work starts (the interpreter, Snakemake's script preamble and the job script's own
imports). Prints one table row per stage:

  jobs, wall-s       the jobs and their wall seconds (Snakemake's benchmark files)
  CPU-s              the jobs' own CPU-seconds: from ``--processes`` (each process's rusage at exit, exact), or
                     else the benchmark files' cpu_time (sampled: it misses part of a job's time)
  start + imports    a fresh ``python`` importing the heavy modules the stage's jobs had imported when they
                     exited (``--processes``: the record of tools/cpu_account/sitecustomize.py), or else what the
                     stage's script imports at its top; least of --repeats, times the jobs
  load               training: reading the feature cache and the demos into memory (the train logs' phases)
  loop               training: the optimiser steps (``fit``); evaluation: the rollouts, of which
  render + physics   evaluation: ``env_step`` + ``reset`` + building the environments (the evaluate logs)
  PVR forward        evaluation: the frozen PVR's forward on every frame
  rest               CPU-s not in the columns before (writing outputs, figures, process exit, ...)

and, with ``--time FILE`` (the output of ``/usr/bin/time -v`` around the run), the whole command's CPU-seconds
against the jobs' (the difference is Snakemake's own scheduling and file checks).

Usage (the run recorded: every Python process appends its CPU-seconds and heavy imports to processes.tsv):
    bash tools/install.sh && AFA_CPU_ACCOUNT=$PWD/processes.tsv PYTHONPATH=tools/cpu_account \
        /usr/bin/time -v -o time.txt .venv/bin/snakemake --cores 2
    .venv/bin/python bench/bench_first_command.py . --time time.txt --processes processes.tsv

A profile, not a timed test: run it on an idle machine; the job columns are only as idle as the run was.
"""

from __future__ import annotations

import argparse
import ast
import collections
import json
import re
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: benchmark folder (or file stem) -> (stage, the workflow script the jobs run)
STAGES = {
    "demos": ("demos", "demos.py"),
    "features": ("features", "features.py"),
    "train": ("train", "train.py"),
    "evaluate": ("evaluate", "evaluate.py"),
    "analysis/features": ("features", "features.py"),  # the same script as the demos' features: one stage
    "analysis/frames": ("analysis: frames", "analysis_frames.py"),
    "analysis/masks": ("analysis: masks", "masks.py"),
    "analysis/metrics": ("analysis: attention metrics", "attention_metrics.py"),
    "analysis/report": ("analysis: report", "analysis_report.py"),
    "report": ("report (tables, Fig. 4)", "report.py"),
    "fig_scenes": ("figures and tables", "fig_scenes.py"),
    "table_pvrs": ("figures and tables", "table_pvrs.py"),
    "textures": ("figures and tables", "textures.py"),
    "fingerprint": ("figures and tables", "fingerprint.py"),
}


def stage_of(tsv: Path, bench_dir: Path) -> tuple[str, str] | None:
    rel = tsv.relative_to(bench_dir).with_suffix("")
    parts = rel.parts
    for key in ("/".join(parts[:2]), parts[0]):
        if key in STAGES:
            return STAGES[key]
    return None


def read_benchmarks(run: Path) -> dict[str, dict[str, float]]:
    """stage -> {jobs, wall, cpu, script} summed over the run's benchmark files."""
    out: dict[str, dict] = collections.defaultdict(lambda: {"jobs": 0, "wall": 0.0, "cpu": 0.0, "scripts": collections.Counter()})
    bench_dir = run / "benchmarks"
    if not bench_dir.is_dir():
        raise SystemExit(f"{bench_dir} does not exist: give the folder a run of `snakemake --cores 2` was made in")
    for tsv in sorted(bench_dir.rglob("*.tsv")):
        hit = stage_of(tsv, bench_dir)
        if hit is None:
            continue
        rows = tsv.read_text().strip().splitlines()
        head, last = rows[0].split("\t"), rows[-1].split("\t")
        rec = dict(zip(head, last))
        s = out[hit[0]]
        s["jobs"] += 1
        s["wall"] += float(rec["s"])
        s["cpu"] += float(rec.get("cpu_time", "nan"))
        s["scripts"][hit[1]] += 1
    return out


_PHASES = re.compile(r"seconds per phase: (\{.*\})")
_COMPONENTS = re.compile(r"env-steps in ([0-9.]+) s .*seconds per component: (\{.*\})")


def read_logs(run: Path) -> dict[str, collections.Counter]:
    """Seconds per phase summed over the train and evaluate logs."""
    sums: dict[str, collections.Counter] = {"train": collections.Counter(), "evaluate": collections.Counter()}
    for log in (run / "logs" / "train").rglob("*.log"):
        for m in _PHASES.finditer(log.read_text(errors="replace")):
            sums["train"].update(json.loads(m.group(1)))
    for log in (run / "logs" / "evaluate").rglob("*.log"):
        for m in _COMPONENTS.finditer(log.read_text(errors="replace")):
            sums["evaluate"]["rollouts"] += float(m.group(1))
            sums["evaluate"].update(json.loads(m.group(2)))
    return sums


def script_imports(script: Path) -> str:
    """The script's import statements (at any depth of its top level), as code a fresh process can run."""
    tree = ast.parse(script.read_text())
    lines = [ast.unparse(n) for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    return "\n".join(["from snakemake import script"] + lines)


def read_processes(record: Path) -> tuple[dict[str, str], dict[str, float], float]:
    """From a cpu_account record: workflow script -> the heavy modules its jobs had imported at exit (the most
    common set), workflow script -> its jobs' CPU-seconds, and Snakemake's own CPU-seconds."""
    seen: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    cpu: dict[str, float] = collections.defaultdict(float)
    snakemake = 0.0
    for line in record.read_text().splitlines():
        secs, heavy, what = line.split("\t")
        if what.startswith("tmp") and what.count(".") >= 2:  # Snakemake's copy of a job script: tmpXXXX.<script>.py
            script = what.split(".", 1)[1]
            seen[script][heavy] += 1
            cpu[script] += float(secs)
        elif what == "snakemake":
            snakemake += float(secs)
    return {script: c.most_common(1)[0][0] for script, c in seen.items()}, dict(cpu), snakemake


def cpu_of(code: str, repeats: int) -> float:
    """Least CPU-seconds (user + system) of a fresh ``python -c code`` over ``repeats`` runs."""
    best = float("inf")
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))
    return best


def gnu_time_cpu(path: Path) -> float:
    text = path.read_text()
    user = float(re.search(r"User time \(seconds\): ([0-9.]+)", text).group(1))
    system = float(re.search(r"System time \(seconds\): ([0-9.]+)", text).group(1))
    return user + system


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="the folder the run was made in (holds benchmarks/ and logs/)")
    ap.add_argument("--time", type=Path, help="/usr/bin/time -v output of the run")
    ap.add_argument("--processes", type=Path, help="the run's AFA_CPU_ACCOUNT record (tools/cpu_account)")
    ap.add_argument("--repeats", type=int, default=3, help="fresh processes per import measurement (least is kept)")
    args = ap.parse_args()
    stages = read_benchmarks(args.run)
    logs = read_logs(args.run)
    floors: dict[str, float] = {}
    heavy, script_cpu, snakemake_cpu = read_processes(args.processes) if args.processes else ({}, {}, float("nan"))
    bare = cpu_of("pass", args.repeats)
    print(f"interpreter start alone: {bare:.2f} CPU-s")
    rows, total = [], collections.Counter()
    for name, s in stages.items():
        if script_cpu:
            s["cpu"] = sum(script_cpu.get(script, 0.0) for script in s["scripts"])
        start = 0.0
        for script, n in s["scripts"].items():
            if script not in floors:
                mods = [m for m in heavy.get(script, "").split("+") if m]
                code = ("import " + ", ".join(mods)) if script in heavy else script_imports(ROOT / "workflow" / "scripts" / script)
                floors[script] = cpu_of(code or "pass", args.repeats)
            start += floors[script] * n
        load = loop = render = pvr = float("nan")
        if name == "train" and logs["train"]:
            load, loop = logs["train"]["load"], logs["train"]["fit"]
        if name == "evaluate" and logs["evaluate"]:
            ev = logs["evaluate"]
            loop = ev["rollouts"]
            render, pvr = ev["env_step"] + ev["reset"] + ev["make_envs"], ev["pvr"]
        known = start + sum(x for x in (load, loop) if x == x)
        rows.append((name, s["jobs"], s["wall"], s["cpu"], start, load, loop, render, pvr, s["cpu"] - known))
        total.update({"jobs": s["jobs"], "cpu": s["cpu"], "start": start})

    def f(x: float) -> str:
        return "" if x != x else f"{x:,.0f}"

    print("\n| stage | jobs | wall-s | CPU-s | start + imports | load | loop | render + physics | PVR forward | rest |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in sorted(rows, key=lambda r: -r[3]):
        print(f"| {r[0]} | {r[1]} | " + " | ".join(f(x) for x in r[2:]) + " |")
    print(f"| **all jobs** | {total['jobs']} | | **{f(total['cpu'])}** | {f(total['start'])} | | | | | |")
    for script, cpu in sorted(floors.items()):
        what = heavy.get(script, "its top-level imports").replace("+", ", ") or "nothing heavy"
        print(f"  start + imports of {script}: {cpu:.2f} CPU-s a job ({what})")
    if args.time:
        whole = gnu_time_cpu(args.time)
        wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([0-9:.]+)", args.time.read_text()).group(1)
        print(f"\nwhole command: {wall} wall, {whole:,.0f} CPU-s; jobs {total['cpu']:,.0f} ({total['cpu'] / whole:.0%}), "
              f"Snakemake's own process {snakemake_cpu:,.0f}, the rest {whole - total['cpu'] - snakemake_cpu:,.0f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
