"""Mask labels against the MuJoCo models of all ten tasks: issue 20, finding 7.

The old labelling called every geom that was neither robot nor table a task object, so the walls of
button-press-wall and pick-place-wall, the shelf, the bins and the fixed halves of the drawer and the button
counted as task-relevant. The paper's mask is the robot arm and the objects of interaction.
"""

import numpy as np
import pytest

from afa.sim.metaworld import TASKS, EnvConfig, VisuomotorEnv
from afa.sim.metaworld.config import TASK_OBJECTS
from afa.sim.metaworld.masks import ROBOT_ROOTS, SCENE_BODIES, geom_labels

pytestmark = pytest.mark.filterwarnings("ignore:Constant")

#: Per task, the bodies of its fixtures (neither robot, nor table, nor moved by the task): all scene.
FIXTURES = {
    "assembly-v3": {"peg"},
    "bin-picking-v3": {"binA", "binB"},
    "box-close-v3": {"box"},
    "button-press-wall-v3": {"buttonbox", "wall"},
    "coffee-pull-v3": {"cm_link", "cmbutton"},
    "disassemble-v3": {"peg"},
    "drawer-open-v3": {"drawercase_link"},
    "peg-insert-side-v3": {"box"},
    "pick-place-wall-v3": {"wall"},
    "shelf-place-v3": {"shelf"},
}


def _movable(model, body: int) -> bool:
    """Whether the body or an ancestor has a degree of freedom (the task can move it)."""
    while body > 0:
        if model.body_dofnum[body] > 0:
            return True
        body = int(model.body_parentid[body])
    return False


def _body_or_root(model, body: int) -> str:
    """A body's name, or its root's when it has none (MetaWorld leaves some fixtures' bodies unnamed)."""
    return model.body(body).name or model.body(model.body_rootid[body]).name


@pytest.fixture(scope="module")
def models():
    out = {}
    for task in TASKS:
        env = VisuomotorEnv(EnvConfig(task, image_size=32, shadows=False))
        out[task] = env.model
        env.close()
    return out


def test_every_task_has_its_objects_listed():
    assert set(TASK_OBJECTS) == set(TASKS) == set(FIXTURES)


@pytest.mark.parametrize("task", TASKS)
def test_labels_against_the_model(models, task):
    m = models[task]
    labels = geom_labels(m, task)
    names = {m.body(b).name for b in range(m.nbody)}
    assert TASK_OBJECTS[task] <= names, "every listed object is a body of the model"
    objects, fixtures = set(), set()
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        root = m.body(m.body_rootid[body]).name
        if root in ROBOT_ROOTS:
            assert labels[g] == 1
            continue
        if root in SCENE_BODIES or m.body(body).name in SCENE_BODIES:
            assert labels[g] == 0
            continue
        name = _body_or_root(m, body)
        (objects if labels[g] == 2 else fixtures).add(name)
        if labels[g] == 2:  # an object of interaction is one the task can move
            assert _movable(m, body), name
    assert objects == TASK_OBJECTS[task]
    assert fixtures == FIXTURES[task]  # walls, shelves, receptacles: scene
    assert (labels == 2).any() and (labels == 1).any()


def test_walls_are_scene(models):
    for task in ("button-press-wall-v3", "pick-place-wall-v3"):
        m = models[task]
        labels = geom_labels(m, task)
        wall = [g for g in range(m.ngeom) if m.body(m.body_rootid[m.geom_bodyid[g]]).name == "wall"]
        assert wall and (labels[wall] == 0).all()


def test_unknown_task_and_missing_body_are_errors(models):
    with pytest.raises(ValueError, match="TASK_OBJECTS"):
        geom_labels(models["box-close-v3"], "reach-v3")
    with pytest.raises(ValueError, match="not in the MuJoCo model"):
        geom_labels(models["box-close-v3"], "shelf-place-v3")  # the box-close model has no shelf-place object


def test_rendered_mask_has_no_wall_pixels_labelled_object():
    env = VisuomotorEnv(EnvConfig("pick-place-wall-v3", image_size=64, shadows=False), masks=True)
    try:
        obs = env.reset("eval", 0)
        wall = np.array([m for m in range(env.model.ngeom)
                         if env.model.body(env.model.body_rootid[env.model.geom_bodyid[m]]).name == "wall"])  # fmt: skip
        assert wall.size and (env._geom_labels[wall] == 0).all()
        assert set(np.unique(obs.mask)) <= {0, 1, 2} and (obs.mask == 2).any()
    finally:
        env.close()
