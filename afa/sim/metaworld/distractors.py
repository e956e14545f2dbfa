"""Distractor objects of the ``distractors`` and ``combined`` domains: purely visual shapes on the table.

A distractor is drawn into the renderer's ``mjvScene`` after every scene update (``add_to_scene``); it is
not part of the MuJoCo model, so it has no mass, no contacts and no effect on the physics: an expert's
actions and states are bit-identical with and without distractors. In the simulator masks its pixels
are labelled "scene" (label 0); ``distractor_mask`` gives them as a separate boolean mask, read from the
same segmentation render (a distractor's segmentation object type is ``mjOBJ_UNKNOWN`` and its object id
its index; real geoms are ``mjOBJ_GEOM`` and the background is -1).

Sampling and placement are split so that a scene stays a pure function of (domain, task, seed, rollout)
while the positions avoid the layout of the episode it is shown in:

- ``sample_distractors`` (no simulator) draws 1-4 shapes, sizes, colours, yaws and, per distractor,
  ``N_CANDIDATES`` candidate positions on the table top, in order of preference;
- ``place_distractors`` (after the episode's reset) keeps, per distractor, the first candidate that is
  clear of the task objects, the goal, the robot's path, the camera's line of sight to them and the
  distractors placed before it, and is in view and not hidden (a ray from the camera to its centre and
  to its top meets nothing first: the table's rim hides much of the table's front edge from low
  cameras). A distractor with no clear candidate is left out (``Placed`` lists the ones shown).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "SHAPES",
    "COUNT_RANGE",
    "HALF_SIZE_RANGE",
    "CLEARANCE",
    "N_CANDIDATES",
    "TABLE_TOP",
    "Distractor",
    "Placed",
    "Keepout",
    "sample_distractors",
    "place_distractors",
    "add_to_scene",
    "distractor_mask",
]

#: Shapes a distractor can take (MuJoCo primitive geoms; upright on the table).
SHAPES: tuple[str, ...] = ("box", "sphere", "cylinder", "capsule", "ellipsoid")
#: Distractors per scene, inclusive (issue 13: 1-4).
COUNT_RANGE: tuple[int, int] = (1, 4)
#: Half-extents of a distractor along each axis in metres, uniform: 1.5-4.5 cm, the size of the task
#: objects (box-close's lid is ~5 cm, the pucks ~2 cm), so a distractor is as salient as what matters.
HALF_SIZE_RANGE: tuple[float, float] = (0.015, 0.045)
#: Free gap in metres between a distractor's footprint and every task object, the goal and the robot's
#: path (the hand and fingers are ~5 cm either side of the path they follow).
CLEARANCE: float = 0.06
#: Candidate positions per distractor; the first clear one is used.
N_CANDIDATES: int = 64
#: The table top of MetaWorld's Sawyer scene (geom of body ``tablelink``): x, y ranges and height (m).
TABLE_TOP: tuple[tuple[float, float], tuple[float, float], float] = ((-0.7, 0.7), (0.2, 1.0), 0.0)
#: Fraction of the half field of view kept free at the image border when checking a distractor is in view.
VIEW_MARGIN: float = 0.08
#: Robot base position on the table plane (body ``base`` of the Sawyer).
ROBOT_BASE_XY: tuple[float, float] = (0.0, 0.0)

_SEG_TYPE = 0  # mjOBJ_UNKNOWN: the segmentation object type of a distractor


@dataclass(frozen=True)
class Distractor:
    """One sampled distractor. ``size`` are MuJoCo geom sizes (half-extents; radius and half-length for
    cylinders and capsules), ``candidates`` xy positions on the table in order of preference."""

    shape: str
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    yaw: float  # radians, about the vertical
    candidates: tuple[tuple[float, float], ...]

    @property
    def radius(self) -> float:
        """Radius of the distractor's footprint on the table (its horizontal bounding circle)."""
        a, b, _ = self.size
        if self.shape == "box":
            return float(np.hypot(a, b))
        if self.shape == "ellipsoid":
            return float(max(a, b))
        return float(a)

    @property
    def half_height(self) -> float:
        """Half of the distractor's vertical extent (it rests on the table)."""
        a, b, c = self.size
        if self.shape == "sphere":
            return float(a)
        if self.shape == "capsule":
            return float(a + b)
        if self.shape == "cylinder":
            return float(b)
        return float(c)

    def to_dict(self) -> dict[str, Any]:
        return {"shape": self.shape, "size": list(self.size), "rgba": list(self.rgba), "yaw": self.yaw}


@dataclass(frozen=True)
class Placed:
    """A distractor at its chosen position (``pos`` is its centre in world coordinates)."""

    distractor: Distractor
    pos: tuple[float, float, float]
    candidate: int  # index of the candidate used

    def to_dict(self) -> dict[str, Any]:
        return {**self.distractor.to_dict(), "pos": list(self.pos), "candidate": self.candidate}


@dataclass(frozen=True)
class Keepout:
    """What distractors keep clear of, taken at an episode's reset.

    Args:
        boxes: (n, 4) world-frame xy bounding rectangles (xmin, ymin, xmax, ymax) of the task objects.
        segments: (m, 2, 2) xy segments of the robot's path (base -> hand -> objects -> goal) and of the
            camera's lines of sight to the objects and the goal.
        cam_pos: (3,) camera position; cam_mat: (3, 3) camera frame (columns x, y, z; looks along -z).
        fovy: vertical field of view in degrees (square images: the same horizontally).
    """

    boxes: np.ndarray
    segments: np.ndarray
    cam_pos: np.ndarray
    cam_mat: np.ndarray
    fovy: float


# ----------------------------------------------------------------------------------------- sampling
def sample_distractors(rng: np.random.Generator) -> tuple[Distractor, ...]:
    """1-4 distractors of random shape, size, colour and yaw, each with its candidate positions."""
    lo, hi = COUNT_RANGE
    n = int(rng.integers(lo, hi + 1))
    (x0, x1), (y0, y1), _ = TABLE_TOP
    out = []
    for _ in range(n):
        shape = SHAPES[int(rng.integers(len(SHAPES)))]
        s = rng.uniform(*HALF_SIZE_RANGE, size=3)
        if shape == "sphere":
            s[1:] = s[0]
        elif shape in ("cylinder", "capsule"):
            s[2] = 0.0
        rgb = rng.random(3)
        yaw = float(rng.uniform(0.0, np.pi))
        r = float(np.hypot(s[0], s[1])) + 0.01  # keep the whole footprint on the table
        cand = np.stack([rng.uniform(x0 + r, x1 - r, N_CANDIDATES), rng.uniform(y0 + r, y1 - r, N_CANDIDATES)], 1)
        out.append(
            Distractor(
                shape=shape,
                size=tuple(float(v) for v in s),
                rgba=(float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0),
                yaw=yaw,
                candidates=tuple((float(a), float(b)) for a, b in cand),
            )
        )
    return tuple(out)


# ---------------------------------------------------------------------------------------- placement
def _point_segment_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Distances from point p (2,) to each segment of seg (m, 2, 2)."""
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    denom = np.maximum((ab * ab).sum(1), 1e-12)
    t = np.clip(((p - a) * ab).sum(1) / denom, 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def _point_box_distance(p: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Distances from point p (2,) to each axis-aligned rectangle (n, 4) (0 inside)."""
    dx = np.maximum(np.maximum(boxes[:, 0] - p[0], p[0] - boxes[:, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[:, 1] - p[1], p[1] - boxes[:, 3]), 0.0)
    return np.hypot(dx, dy)


def in_view(point: np.ndarray, keepout: Keepout, margin: float = VIEW_MARGIN) -> bool:
    """Whether a world point projects inside the (square) image, ``margin`` of the half-width from the edge."""
    local = keepout.cam_mat.T @ (np.asarray(point, dtype=np.float64) - keepout.cam_pos)
    if local[2] >= 0:  # behind the camera
        return False
    half = np.tan(np.deg2rad(keepout.fovy) / 2) * (1 - margin)
    return bool(abs(local[0] / -local[2]) < half and abs(local[1] / -local[2]) < half)


def place_distractors(
    distractors: tuple[Distractor, ...],
    keepout: Keepout,
    unobstructed: Callable[[np.ndarray], bool] | None = None,
) -> tuple[Placed, ...]:
    """Each distractor at its first candidate that is clear of ``keepout`` and of those placed before it.

    A candidate is clear when its footprint is at least ``CLEARANCE`` from every task-object rectangle
    and every path / line-of-sight segment, does not touch an earlier distractor, and its centre and top
    are in view and (if ``unobstructed`` is given: world point -> whether the camera sees it) not hidden.
    Deterministic: the same distractors, keep-out and scene give the same placement.
    """
    placed: list[Placed] = []
    z_table = TABLE_TOP[2]
    for d in distractors:
        r = d.radius
        for k, (x, y) in enumerate(d.candidates):
            p = np.array([x, y])
            if len(keepout.boxes) and _point_box_distance(p, keepout.boxes).min() < r + CLEARANCE:
                continue
            if len(keepout.segments) and _point_segment_distance(p, keepout.segments).min() < r + CLEARANCE:
                continue
            if any(np.hypot(x - q.pos[0], y - q.pos[1]) < r + q.distractor.radius + 0.01 for q in placed):
                continue
            h = d.half_height
            centre = np.array([x, y, z_table + h])
            top = centre + [0.0, 0.0, h]
            if not (in_view(centre, keepout) and in_view(top, keepout)):
                continue
            if unobstructed is not None and not (unobstructed(centre) and unobstructed(top)):
                continue
            placed.append(Placed(d, (float(x), float(y), float(z_table + h)), k))
            break
    return tuple(placed)


def keepout_from_state(
    object_geoms: np.ndarray,
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    geom_aabb: np.ndarray,
    path_points: np.ndarray,
    cam_pos: np.ndarray,
    cam_mat: np.ndarray,
    fovy: float,
) -> Keepout:
    """Build the keep-out of an episode from the simulator state at its reset.

    Args:
        object_geoms: indices of the task-object geoms (mask label 2).
        geom_xpos, geom_xmat, geom_aabb: MuJoCo's per-geom world positions, (ngeom, 9) frames and local
            bounding boxes (centre, half-size).
        path_points: (k, 3) the hand's start, the objects' and the goal's positions, in the order the
            robot visits them.
    """
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    boxes = []
    for g in object_geoms:
        c, s = geom_aabb[g, :3], geom_aabb[g, 3:]
        corners = geom_xpos[g] + (c + signs * s) @ geom_xmat[g].reshape(3, 3).T  # (8, 3)
        boxes.append([corners[:, 0].min(), corners[:, 1].min(), corners[:, 0].max(), corners[:, 1].max()])
    base = np.asarray(ROBOT_BASE_XY, dtype=np.float64)
    pts = np.asarray(path_points, dtype=np.float64)[:, :2]
    segs = [(base, p) for p in pts]  # the arm sweeps over the table between its base and the hand
    segs += [(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
    cam_xy = np.asarray(cam_pos, dtype=np.float64)[:2]
    segs += [(p, cam_xy) for p in pts[1:]]  # lines of sight: nothing in front of the objects and goal
    for b in boxes:  # ... nor in front of any part of a task object
        segs.append((np.array([(b[0] + b[2]) / 2, (b[1] + b[3]) / 2]), cam_xy))
    return Keepout(
        boxes=np.asarray(boxes, dtype=np.float64).reshape(-1, 4),
        segments=np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2),
        cam_pos=np.asarray(cam_pos, dtype=np.float64).copy(),
        cam_mat=np.asarray(cam_mat, dtype=np.float64).reshape(3, 3).copy(),
        fovy=float(fovy),
    )


# ---------------------------------------------------------------------------------------- rendering
def add_to_scene(scene: Any, placed: tuple[Placed, ...]) -> None:
    """Append the placed distractors to an updated ``mujoco.MjvScene`` as user geoms (no physics)."""
    import mujoco

    types = {
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
        "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
        "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    }
    if scene.ngeom + len(placed) > scene.maxgeom:
        raise RuntimeError(
            f"the render scene holds {scene.maxgeom} geoms and {scene.ngeom} are used: no room for "
            f"{len(placed)} distractors; build the renderer with a larger max_geom"
        )
    for k, p in enumerate(placed):
        d = p.distractor
        c, s = np.cos(d.yaw), np.sin(d.yaw)
        mat = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        i = scene.ngeom
        g = scene.geoms[i]
        mujoco.mjv_initGeom(
            g,
            int(types[d.shape]),
            np.asarray(d.size, dtype=np.float64),
            np.asarray(p.pos, dtype=np.float64),
            mat.reshape(-1),
            np.asarray(d.rgba, dtype=np.float32),
        )
        g.category = int(mujoco.mjtCatBit.mjCAT_STATIC)  # drawn, shadowed and reflected like the table
        g.objtype = _SEG_TYPE
        g.objid = k
        g.segid = i  # the segmentation render encodes segid; the python renderer maps it back to (objid, objtype)
        scene.ngeom = i + 1


def distractor_mask(seg: np.ndarray) -> np.ndarray:
    """Boolean (H, W) mask of distractor pixels from a (H, W, 2) segmentation render (object id, type)."""
    return (seg[..., 1] == _SEG_TYPE) & (seg[..., 0] >= 0)
