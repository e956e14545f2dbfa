"""docs/python.md, the Python quick start, runs as a doctest: a feature cache from a real PVR, a pooling and
a policy that round-trips through its checkpoint, a step of the SO-101 twin. What the page prints is what the
code prints."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow  # EfficientNet-Lite0 on 4 frames and one MuJoCo scene, ~30 s on 2 cores


def test_python_quick_start_runs_as_printed():
    page = ROOT / "docs" / "python.md"
    assert page.read_text().count(">>> ") >= 20, "the quick start lost its examples"
    # A fresh interpreter in the repository's root, as a reader runs it (the weights folder is relative).
    cmd = [sys.executable, "-m", "doctest", "-o", "NORMALIZE_WHITESPACE", str(page)]
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0 and "Failed example" not in res.stdout, res.stdout[-4000:] + res.stderr[-2000:]
