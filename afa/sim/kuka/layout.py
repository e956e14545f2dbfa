"""Scenes of the KUKA pushing twin as pure functions of (domain, seed, rollout): the block's start pose,
distractors, lighting.

The paper's second real-world task (its Sec. IV-D, Table II): a KUKA LBR iiwa 14 pushes an object across a
table into a target region. Here (metres, radians; the arm's base at the origin on the table top, +x
forward, z up):

- the block (``BLOCK_HALF``: 12 x 6 x 5 cm, red) is pushed to a fixed target pose ``TARGET`` (x, y, yaw); it
  starts ``START_RADIUS`` from the target's centre, at a bearing in ``START_BEARING_DEG`` either side (to the
  arm's left or right of the target, never straight behind or in front, where the arm's reach ends), its
  yaw ``START_YAW_DEG`` either way from the target's (a rectangle repeats every 180 degrees);
- success (``afa.sim.kuka.env.on_target``): the block's centre within ``POS_TOL`` of the target's and its
  yaw within ``YAW_TOL_DEG`` (modulo 180 degrees) at the end of the episode;
- domains as the SO-101 twin's: ``id``, ``distractors`` (1-7 of the same 20 items, ``afa.sim.tabletop.items``,
  clear of the block's start, the target and the corridor between them and the arm), ``lighting`` (the key
  light's direction, colour and brightness changed, ``afa.sim.tabletop.layout.sample_light``) and ``ood`` (both).

Nothing here touches MuJoCo: a ``Layout`` is plain numbers, applied to a model by ``afa.sim.kuka.scene``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from afa.core.utils import stable_hash
from afa.sim.tabletop import layout as kit
from afa.sim.tabletop.layout import CLEARANCE, DOMAINS, MAX_DISTRACTORS, Light, PlacedItem

__all__ = ["DOMAINS", "BLOCK_HALF", "TARGET", "START_RADIUS", "START_BEARING_DEG", "START_YAW_DEG", "POS_TOL",
           "YAW_TOL_DEG", "MAX_DISTRACTORS", "CLEARANCE", "Light", "PlacedItem", "Layout", "sample_layout",
           "yaw_error", "corridor_distance", "check_clear"]

BLOCK_HALF = (0.06, 0.03, 0.025)
#: The target pose of the block's centre (x, y, yaw).
TARGET = (0.58, 0.0, 0.0)
START_RADIUS = (0.07, 0.13)
#: The start's bearing from the target, measured from +y (the arm's left); mirrored to the right at random.
START_BEARING_DEG = (-35.0, 35.0)
START_YAW_DEG = 45.0
POS_TOL = 0.02
YAW_TOL_DEG = 10.0
#: Where items may stand: a box of the table in the cameras' view, around the workspace ((x0, x1), (y0, y1)).
ITEM_AREA = ((0.30, 0.90), (-0.42, 0.42))
BASE_RADIUS = 0.15


def yaw_error(yaw: float, target: float = TARGET[2]) -> float:
    """Signed yaw error (rad) of a block that repeats every pi: ``target - yaw`` folded into [-pi/2, pi/2)."""
    return float((target - yaw + np.pi / 2) % np.pi - np.pi / 2)


@dataclass(frozen=True)
class Layout:
    """Everything a rollout's scene varies."""

    domain: str
    seed: int
    rollout: int
    block_x: float
    block_y: float
    block_yaw: float
    light: Light = Light()
    items: tuple[PlacedItem, ...] = field(default_factory=tuple)

    @property
    def block_xy(self) -> np.ndarray:
        return np.array([self.block_x, self.block_y])

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _rng(*parts: object) -> np.random.Generator:
    return np.random.default_rng([stable_hash("kuka-push", *parts[:1]), *parts[1:]])


def corridor_distance(p: np.ndarray, start_xy: np.ndarray) -> np.ndarray:
    """Distance (m) of points p (..., 2) from the segments start->target, base->start and base->target.

    The block sweeps the first; the arm's links lie over the other two.
    """
    base, goal = np.zeros(2), np.asarray(TARGET[:2])
    return kit.segment_distance(p, ((start_xy, goal), (base, start_xy), (base, goal)))


def check_clear(xy: np.ndarray, radius: float, start_xy: np.ndarray, placed: list[tuple[np.ndarray, float]]) -> bool:
    """Is an item of footprint ``radius`` at ``xy`` clear of the block's sweep, the arm and earlier items?"""
    xy = np.asarray(xy, np.float64)
    reach = float(np.hypot(*BLOCK_HALF[:2]))  # the block's footprint radius, at any yaw
    if corridor_distance(xy, start_xy) < CLEARANCE + radius + reach + 0.03:  # + the pusher's approach
        return False
    if np.linalg.norm(xy) < CLEARANCE + radius + BASE_RADIUS:
        return False
    return kit.clear_of_placed(xy, radius, placed)


def _place_items(rng: np.random.Generator, start_xy: np.ndarray) -> tuple[PlacedItem, ...]:
    def spots(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        (x0, x1), (y0, y1) = ITEM_AREA
        return rng.uniform(x0, x1, kit.N_CANDIDATES), rng.uniform(y0, y1, kit.N_CANDIDATES)

    return kit.place_items(rng, spots, lambda xy, radius, placed: check_clear(xy, radius, start_xy, placed))


def sample_layout(domain: str, seed: int, rollout: int) -> Layout:
    """The scene of rollout ``rollout`` of seed ``seed`` in ``domain``; the same arguments give the same scene.

    The block's start is drawn from a stream of its own per (seed, rollout), shared by every domain, so a
    policy meets the same start poses in and out of domain and only the distractors and light change.
    """
    kit.check_domain(domain, "pushing")
    kit.check_scene_index(seed=seed, rollout=rollout)
    pose = _rng("block", int(seed), int(rollout))
    r = pose.uniform(*START_RADIUS)
    bearing = np.deg2rad(pose.uniform(*START_BEARING_DEG)) + (0.0 if pose.random() < 0.5 else np.pi)
    x = TARGET[0] - r * np.sin(bearing)
    y = TARGET[1] + r * np.cos(bearing)
    yaw = TARGET[2] + float(np.deg2rad(pose.uniform(-START_YAW_DEG, START_YAW_DEG)))
    rng = _rng(domain, int(seed), int(rollout))
    start = np.array([x, y])
    items, light = kit.distractors_and_light(domain, rng, lambda g: _place_items(g, start))
    return Layout(domain, int(seed), int(rollout), float(x), float(y), yaw, light, items)
