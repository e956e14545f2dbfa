"""The layout pieces every tabletop world shares: domains, the key light, placed items, clearance, index checks.

A world's own ``layout`` module draws its task's objects (a box on an arc, a block beside a target) and
calls these for the rest, so the distractors and the light of ``distractors`` / ``lighting`` / ``ood`` are
drawn the same way in every world:

- ``DOMAINS``: ``id`` (no distractors, the demonstrations' light), ``distractors`` (1 to ``MAX_DISTRACTORS``
  of the 20 items of ``afa.sim.tabletop.items``, each clear of the task's objects and the arm's path),
  ``lighting`` (the key light's direction, colour and brightness changed) and ``ood`` (both);
- ``sample_light``: a changed key light; ``place_items``: the distractors, each at the first of
  ``N_CANDIDATES`` candidate spots the world's clearance rule accepts;
- ``segment_distance``: distance from a set of segments (the arm's path, the block's sweep).

Nothing here touches MuJoCo: a layout is plain numbers, applied to a model by the world's scene.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DOMAINS", "MAX_DISTRACTORS", "CLEARANCE", "N_CANDIDATES", "Light", "PlacedItem", "sample_light",
           "place_items", "clear_of_placed", "segment_distance", "check_scene_index", "check_domain", "distractors_and_light"]

DOMAINS: tuple[str, ...] = ("id", "distractors", "lighting", "ood")
#: Out of domain: 1..MAX_DISTRACTORS items (the paper: "up to 7").
MAX_DISTRACTORS = 7
#: Free gap (m) between an item's footprint and the task's objects, the base and the arm's path.
CLEARANCE = 0.04
N_CANDIDATES = 64


@dataclass(frozen=True)
class Light:
    """The key light: direction (unit, pointing down), diffuse RGB and the headlight's ambient level."""

    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    diffuse: tuple[float, float, float] = (0.8, 0.8, 0.8)
    ambient: float = 0.35


@dataclass(frozen=True)
class PlacedItem:
    """One distractor: its catalogue index, position on the table (x, y) and yaw (rad)."""

    item: int
    x: float
    y: float
    yaw: float


def sample_light(rng: np.random.Generator) -> Light:
    """A changed key light: tilted 30-60 degrees at a random azimuth, a random colour and ambient level."""
    tilt, az = np.deg2rad(rng.uniform(30, 60)), rng.uniform(-np.pi, np.pi)
    d = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)])
    colour = rng.uniform(0.35, 1.0, 3)
    colour = colour / colour.max() * rng.uniform(0.5, 1.0)
    return Light(tuple(float(v) for v in d), tuple(float(v) for v in colour), float(rng.uniform(0.1, 0.5)))


def place_items(rng: np.random.Generator, candidates: Callable[[np.random.Generator], tuple[np.ndarray, np.ndarray]],
                clear: Callable[[np.ndarray, float, list[tuple[np.ndarray, float]]], bool]) -> tuple[PlacedItem, ...]:
    """1..MAX_DISTRACTORS distinct items; each at the first candidate (x, y) that ``clear`` accepts, or left out.

    Args:
        candidates: ``rng -> (xs, ys)``, ``N_CANDIDATES`` spots where an item may stand (drawn per item).
        clear: ``(xy, radius, placed) -> bool``, the world's clearance rule; ``placed`` holds (xy, radius) of
            the items already placed.
    """
    from afa.sim.tabletop.items import ITEMS

    n = int(rng.integers(1, MAX_DISTRACTORS + 1))
    chosen = rng.choice(len(ITEMS), size=n, replace=False)
    placed: list[tuple[np.ndarray, float]] = []
    out = []
    for k in chosen:
        xs, ys = candidates(rng)
        yaw = float(rng.uniform(-np.pi, np.pi))
        for x, y in zip(xs, ys):
            xy = np.array([x, y])
            if clear(xy, ITEMS[k].radius, placed):
                placed.append((xy, ITEMS[k].radius))
                out.append(PlacedItem(int(k), float(x), float(y), yaw))
                break
    return tuple(out)


def clear_of_placed(xy: np.ndarray, radius: float, placed: list[tuple[np.ndarray, float]]) -> bool:
    """Is a footprint at ``xy`` at least 1 cm clear of every placed item's?"""
    return all(np.linalg.norm(xy - q) >= radius + r + 0.01 for q, r in placed)


def segment_distance(p: np.ndarray, segments: Sequence[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Distance (m) of points p (..., 2) from the nearest of the segments (a, b)."""
    p = np.asarray(p, np.float64)
    out = np.full(p.shape[:-1], np.inf)
    for a, b in segments:
        ab = b - a
        t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(p - (a + t[..., None] * ab), axis=-1))
    return out


def check_domain(domain: str, what: str = "twin") -> None:
    if domain not in DOMAINS:
        raise ValueError(f"unknown {what} domain {domain!r}; domains: {', '.join(DOMAINS)}")


def check_scene_index(**values: object) -> None:
    """Refuse a seed or rollout index that is not an integer >= 0, naming it."""
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {v!r}")


def distractors_and_light(domain: str, rng: np.random.Generator, place: Callable[[np.random.Generator], tuple]
                          ) -> tuple[tuple[PlacedItem, ...], Light]:
    """The domain's distractors (``place(rng)``) and light, drawn in that order from ``rng``."""
    items = place(rng) if domain in ("distractors", "ood") else ()
    light = sample_light(rng) if domain in ("lighting", "ood") else Light()
    return items, light
