"""Fixtures the whole suite shares: one tiny end-to-end run of the workflow per test session.

``tiny_run`` runs every rule of tests/config/tiny.yaml once, in a session temporary folder (never the
repository's results/), the first time a test asks for it; the end-to-end test asserts on it and the
SLURM tests compare their runs with it. The suite runs in two pytest-xdist workers (pyproject.toml), one
test file per worker at a time, the longest files first (``pytest_collection_modifyitems``); the workers
share one tiny run through a file lock, so it runs once per session whichever worker asks first. Each
session gets its own folder, so concurrent test runs of other people do not collide. A test that asks for the
tiny run is marked ``e2e``, so ``-m "not slurm and not e2e"`` leaves out every workflow run. The terminal summary
ends with the peak memory of every pytest process and the tests that raised it most.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from filelock import FileLock

from afa.core.sched import reset_realtime_threads

# The project's default backend (afa.sim.gl), set before any test module imports mujoco: a test that
# imports mujoco directly would otherwise pick GLFW, which aborts the process without a display.
os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "config" / "tiny.yaml"


def snakemake_env() -> dict[str, str]:
    return dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))


def _session_root(tmp_path_factory) -> Path:
    """The folder every worker of this session shares (the parent of the workers' own base folders)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """(run folder, the finished snakemake process) of the whole tiny DAG, run locally on 2 cores."""
    root = _session_root(tmp_path_factory)
    workdir, record = root / "tiny_run", root / "tiny_run.json"
    with FileLock(str(root / "tiny_run.lock")):
        if not record.exists():
            workdir.mkdir(exist_ok=True)
            # about 4 min on 2 idle cores; the timeout leaves room for a machine that others share
            res = subprocess.run(
                [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--cores", "2",
                 "--configfile", str(TINY), "--directory", str(workdir)],
                cwd=ROOT, env=snakemake_env(), capture_output=True, text=True, timeout=3600,
            )  # fmt: skip
            tmp = record.with_suffix(".part")
            tmp.write_text(json.dumps({"args": res.args, "returncode": res.returncode,
                                       "stdout": res.stdout, "stderr": res.stderr}))  # fmt: skip
            tmp.replace(record)
    done = json.loads(record.read_text())
    return workdir, subprocess.CompletedProcess(**done)


def _file_rank(items) -> int:
    """When a test file runs: the SLURM runs first (their cluster grid does not wait for the tiny run; they
    ask for it at the end), then the first file that needs the tiny run (its worker makes the run while the
    cluster works), the other slow files, the quick ones, and the other tiny-run users last. xdist hands the
    files out in this order (--no-loadscope-reorder): the longest chains start first, not last."""
    marks = {m.name for item in items for m in item.iter_markers()}
    if "slurm" in marks:
        return 0
    if any("tiny_run" in item.fixturenames for item in items):
        return 4
    return 2 if marks & {"slow", "e2e"} else 3


def pytest_collection_modifyitems(config, items):
    by_file: dict[str, list] = {}
    for item in items:
        if "tiny_run" in item.fixturenames:  # asserts on the tiny end-to-end run: deselected by -m "not e2e"
            item.add_marker(pytest.mark.e2e)
        by_file.setdefault(item.nodeid.split("::")[0], []).append(item)
    ranks = {f: _file_rank(group) for f, group in by_file.items()}
    first_user = next((f for f, r in ranks.items() if r == 4), None)
    if first_user is not None:
        ranks[first_user] = 1  # starts the tiny run at once, beside the SLURM file
    ranked = [by_file[f] for f in sorted(by_file, key=lambda f: ranks[f])]  # stable within a rank
    items[:] = [item for group in ranked for item in group]


@pytest.fixture(autouse=True)
def _no_realtime_threads_left():
    """A test that leaves a thread of this worker on a real-time policy fails, and the thread goes back to
    SCHED_OTHER: everything the worker starts later (a browser, a snakemake run) would inherit FIFO 99 and
    could starve both cores (SVT-AV1 as root, afa.core.sched)."""
    yield
    left = reset_realtime_threads()
    if left:
        pytest.fail(f"threads {left} of this test process were left on a real-time scheduling policy (SVT-AV1 "
                    "switches the thread that opens an encoder to SCHED_FIFO 99 as root): wrap the LeRobot "
                    "video writing in afa.core.sched.keep_scheduling()", pytrace=False)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # ru_maxrss is in KiB on Linux


_RAISED: list[tuple[float, str]] = []  # (peak after the test in MB, test id) where a test raised the peak


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    before = _peak_rss_mb()
    try:
        return (yield)
    finally:
        after = _peak_rss_mb()
        if after > before + 64:  # the tests that raised this process's peak memory by more than 64 MB
            _RAISED.append((after, item.nodeid))


def pytest_sessionfinish(session):
    workeroutput = getattr(session.config, "workeroutput", None)
    # an xdist worker: its peak and the tests that raised it go back to the controller
    if workeroutput is not None:
        workeroutput["peak_rss_mb"] = _peak_rss_mb()
        workeroutput["raised_peak"] = sorted(_RAISED, reverse=True)[:3]


_PEAKS: dict[str, float] = {}


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    out = getattr(node, "workeroutput", {})
    if out.get("peak_rss_mb") is not None:
        _PEAKS[node.gateway.id] = out["peak_rss_mb"]
        _RAISED.extend((mb, f"{node.gateway.id} {test}") for mb, test in out.get("raised_peak", []))


def pytest_terminal_summary(terminalreporter):
    peaks = dict(_PEAKS, controller=_peak_rss_mb())
    terminalreporter.write_line(
        "peak memory (RSS) per pytest process: "
        + ", ".join(f"{k} {v / 1024:.2f} GiB" for k, v in sorted(peaks.items()))
    )
    for mb, test in sorted(_RAISED, reverse=True)[:3]:  # the three highest, over every process
        terminalreporter.write_line(f"  peak raised to {mb / 1024:.2f} GiB by {test}")
