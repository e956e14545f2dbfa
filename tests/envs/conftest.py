import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="module")
def box_env():
    """box-close at 64 px, no shadows, with masks: shared by the tests of one module."""
    from afa.envs import EnvConfig, VisuomotorEnv

    env = VisuomotorEnv(EnvConfig("box-close-v3", image_size=64, shadows=False), masks=True)
    yield env
    env.close()


def pytest_collection_modifyitems(items):
    # MetaWorld's scripted policies warn on every action that they exceed [-1, 1] (the env clips)
    for item in items:
        item.add_marker(pytest.mark.filterwarnings("ignore:Constant"))
