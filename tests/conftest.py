"""Fixtures the whole suite shares: one tiny end-to-end run of the workflow per test session.

``tiny_run`` runs every rule of tests/config/tiny.yaml once, in a session temporary folder (never the
repository's results/), the first time a test asks for it; the end-to-end test asserts on it and the
SLURM tests compare their runs with it. Each pytest process gets its own folder, so concurrent test runs
of other people do not collide.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

# The project's default backend (afa.sim.gl), set before any test module imports mujoco: a test that
# imports mujoco directly would otherwise pick GLFW, which aborts the process without a display.
os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "config" / "tiny.yaml"


def snakemake_env() -> dict[str, str]:
    return dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """(run folder, the finished snakemake process) of the whole tiny DAG, run locally on 2 cores."""
    workdir = tmp_path_factory.mktemp("tiny_run")
    # about 4 min on 2 idle cores; the timeout leaves room for a machine that others share
    res = subprocess.run(
        [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--cores", "2",
         "--configfile", str(TINY), "--directory", str(workdir)],
        cwd=ROOT, env=snakemake_env(), capture_output=True, text=True, timeout=3600,
    )  # fmt: skip
    return workdir, res
