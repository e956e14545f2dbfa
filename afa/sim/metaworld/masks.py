"""Per-pixel robot / task-object / scene labels from MuJoCo's segmentation rendering.

Robot: every geom under the Sawyer's root bodies. Task object: the objects of interaction of the task
(``afa.sim.metaworld.config.TASK_OBJECTS``: the bodies the task moves). Scene: everything else, walls, shelves,
receptacles and other fixed fixtures included (the paper's mask is "the robot arm and objects of interaction").
"""

from __future__ import annotations

import mujoco
import numpy as np

from afa.sim.metaworld.config import TASK_OBJECTS

__all__ = ["SCENE_BODIES", "ROBOT_ROOTS", "geom_labels", "fixture_geoms", "labels_from_segmentation"]

#: Root bodies of the static scene (table, floor, walls around the table).
SCENE_BODIES: frozenset[str] = frozenset({"world", "tablelink", "RetainingWall"})
#: Root bodies of the robot (the Sawyer arm hangs under ``base``; ``mocap`` drives the hand).
ROBOT_ROOTS: frozenset[str] = frozenset({"base", "mocap"})


def _body_chain(model: mujoco.MjModel, body: int) -> list[str]:
    """Names of ``body`` and its ancestors up to (not including) the world."""
    out = []
    while body > 0:
        out.append(model.body(body).name)
        body = int(model.body_parentid[body])
    return out


def fixture_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Indices of the geoms that are neither robot nor table/floor: task objects and task fixtures (walls,
    shelves, receptacles). Distractors keep out of all of them."""
    out = []
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        root = model.body(model.body_rootid[body]).name
        if root not in ROBOT_ROOTS and root not in SCENE_BODIES and model.body(body).name not in SCENE_BODIES:
            out.append(g)
    return np.array(out, dtype=np.int64)


def geom_labels(model: mujoco.MjModel, task: str) -> np.ndarray:
    """Label of every geom: 0 scene, 1 robot, 2 object of interaction (``afa.sim.metaworld.MASK_LABELS``).

    Raises:
        ValueError: ``task`` has no entry in ``TASK_OBJECTS``, or one of its bodies is not in the model.
    """
    if task not in TASK_OBJECTS:
        raise ValueError(f"no objects of interaction listed for task {task!r}; add it to TASK_OBJECTS")
    names = {model.body(b).name for b in range(model.nbody)}
    missing = sorted(TASK_OBJECTS[task] - names)
    if missing:
        raise ValueError(f"task {task!r}: bodies {missing} of TASK_OBJECTS are not in the MuJoCo model; update the list")
    labels = np.zeros(model.ngeom, dtype=np.uint8)
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        if model.body(model.body_rootid[body]).name in ROBOT_ROOTS:
            labels[g] = 1
        elif TASK_OBJECTS[task].intersection(_body_chain(model, body)):
            labels[g] = 2
    return labels


def labels_from_segmentation(seg: np.ndarray, lut: np.ndarray) -> np.ndarray:
    """Map a (H, W, 2) segmentation render (object id, object type) to (H, W) uint8 labels."""
    ids, types = seg[..., 0], seg[..., 1]
    out = np.zeros(ids.shape, dtype=np.uint8)
    is_geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
    out[is_geom] = lut[ids[is_geom]]
    return out
