"""A bad or unusable MUJOCO_GL ends with the project's message naming the values that work."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

SCRIPT = """
from afa.sim.metaworld import EnvConfig
from afa.sim.metaworld.env import VisuomotorEnv
env = VisuomotorEnv(EnvConfig(task="button-press-wall-v3", image_size=64))
env.reset("train", 0)
"""


@pytest.mark.parametrize("backend", ["bogus", "glfw"])
def test_unusable_backend_ends_with_the_working_values(backend):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = backend
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=180)
    assert res.returncode != 0
    tail = res.stderr.strip().splitlines()[-6:]
    text = "\n".join(tail)
    assert tail[0].startswith("afa.sim.gl.GLBackendError") and f"MUJOCO_GL={backend}" in tail[0], text
    assert "MUJOCO_GL=egl" in text and "MUJOCO_GL=osmesa" in text, text
    assert "AttributeError" not in res.stderr and "invalid value for environment variable" not in res.stderr
