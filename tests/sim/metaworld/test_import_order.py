"""A process that renders and then imports the vision stack must not crash (torchvision after EGL)."""

import os
import subprocess
import sys

CODE = """
from afa.sim.metaworld import EnvConfig, VisuomotorEnv
env = VisuomotorEnv(EnvConfig(task="button-press-wall-v3", image_size=32))
env.reset("train", 0)
env.render()
import timm  # imports torchvision, which segfaults if first imported after an EGL context rendered
print("ok", timm.__name__)
env.close()
"""


def test_render_then_import_timm():
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    res = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    assert "ok timm" in res.stdout
