import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="module")
def box_env():
    """box-close at 64 px, no shadows, with masks: shared by the tests of one module."""
    from afa.sim.metaworld import EnvConfig, VisuomotorEnv

    env = VisuomotorEnv(EnvConfig("box-close-v3", image_size=64, shadows=False), masks=True)
    yield env
    env.close()
