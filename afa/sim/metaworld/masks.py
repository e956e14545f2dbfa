"""Per-pixel robot / task-object / scene labels from MuJoCo's segmentation rendering."""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["SCENE_BODIES", "ROBOT_ROOTS", "geom_labels", "labels_from_segmentation"]

#: Root bodies of the static scene (table, floor, walls around the table).
SCENE_BODIES: frozenset[str] = frozenset({"world", "tablelink", "RetainingWall"})
#: Root bodies of the robot (the Sawyer arm hangs under ``base``; ``mocap`` drives the hand).
ROBOT_ROOTS: frozenset[str] = frozenset({"base", "mocap"})


def geom_labels(model: mujoco.MjModel) -> np.ndarray:
    """Label of every geom: 0 scene, 1 robot, 2 task object (``afa.sim.metaworld.MASK_LABELS``). (ngeom,) uint8."""
    labels = np.full(model.ngeom, 2, dtype=np.uint8)
    for g in range(model.ngeom):
        root = model.body(model.body_rootid[model.geom_bodyid[g]]).name
        body = model.body(model.geom_bodyid[g]).name
        if root in ROBOT_ROOTS:
            labels[g] = 1
        elif root in SCENE_BODIES or body in SCENE_BODIES:
            labels[g] = 0
    return labels


def labels_from_segmentation(seg: np.ndarray, lut: np.ndarray) -> np.ndarray:
    """Map a (H, W, 2) segmentation render (object id, object type) to (H, W) uint8 labels."""
    ids, types = seg[..., 0], seg[..., 1]
    out = np.zeros(ids.shape, dtype=np.uint8)
    is_geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
    out[is_geom] = lut[ids[is_geom]]
    return out
