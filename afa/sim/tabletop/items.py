"""The tabletop worlds' 20 distractor items: everyday objects built procedurally from MuJoCo primitives.

Each item is a static body of one to three geoms (no contacts: ``contype = conaffinity = 0``, so, as with
the MetaWorld distractors, they never change the physics; they are kept clear of the arm's path instead).
Shapes, sizes, colours and textures differ (MuJoCo's builtin checker / gradient textures; no image
files), so nothing needs a licence beyond this code's (recorded in ``resources/so101/LICENSES.md``).
Sizes are metres, half-extents as MuJoCo's ``size``; parts are placed relative to the item's footprint
centre on the table, z up from the table top.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Part", "Item", "ITEMS", "TEXTURES"]


@dataclass(frozen=True)
class Part:
    geom: str  # box, sphere, cylinder, capsule, ellipsoid
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)  # radians, xyz
    texture: str | None = None  # a key of TEXTURES


@dataclass(frozen=True)
class Item:
    name: str
    parts: tuple[Part, ...]
    radius: float  # footprint radius on the table (m), for the clearance check


#: Builtin textures: name -> (builtin, rgb1, rgb2, repeat).
TEXTURES: dict[str, tuple[str, tuple[float, ...], tuple[float, ...], int]] = {
    "rubik": ("checker", (0.9, 0.1, 0.1), (0.95, 0.85, 0.1), 3),
    "chess": ("checker", (0.95, 0.95, 0.9), (0.1, 0.1, 0.1), 4),
    "cover": ("gradient", (0.1, 0.2, 0.6), (0.8, 0.3, 0.1), 1),
    "label": ("checker", (0.95, 0.95, 0.95), (0.1, 0.5, 0.2), 2),
}

_PI2 = 1.5707963


def _c(r, g, b, a=1.0):
    return (r, g, b, a)


ITEMS: tuple[Item, ...] = (
    Item("mug", (Part("cylinder", (0.035, 0.045), (0, 0, 0.045), _c(0.9, 0.9, 0.85)),
                 Part("capsule", (0.008, 0.022), (0.043, 0, 0.045), _c(0.9, 0.9, 0.85))), 0.05),
    Item("soda_can", (Part("cylinder", (0.033, 0.06), (0, 0, 0.06), _c(0.8, 0.05, 0.05)),), 0.035),
    Item("apple", (Part("sphere", (0.035,), (0, 0, 0.035), _c(0.7, 0.1, 0.1)),
                   Part("capsule", (0.003, 0.006), (0, 0, 0.072), _c(0.35, 0.2, 0.05))), 0.036),
    Item("orange", (Part("sphere", (0.037,), (0, 0, 0.037), _c(1.0, 0.55, 0.05)),), 0.038),
    Item("banana", (Part("capsule", (0.016, 0.06), (0, 0, 0.016), _c(0.95, 0.85, 0.2), (0, _PI2, 0.3)),), 0.08),
    Item("tennis_ball", (Part("sphere", (0.032,), (0, 0, 0.032), _c(0.75, 0.9, 0.2)),), 0.033),
    Item("book", (Part("box", (0.075, 0.055, 0.015), (0, 0, 0.015), _c(1, 1, 1), texture="cover"),), 0.095),
    Item("smartphone", (Part("box", (0.037, 0.075, 0.004), (0, 0, 0.004), _c(0.05, 0.05, 0.07)),), 0.085),
    Item("rubik_cube", (Part("box", (0.028, 0.028, 0.028), (0, 0, 0.028), _c(1, 1, 1), texture="rubik"),), 0.04),
    Item("marker", (Part("capsule", (0.009, 0.06), (0, 0, 0.009), _c(0.1, 0.3, 0.9), (0, _PI2, 0)),
                    Part("cylinder", (0.01, 0.015), (0.06, 0, 0.01), _c(0.05, 0.05, 0.05), (0, _PI2, 0))), 0.08),
    Item("water_bottle", (Part("cylinder", (0.03, 0.09), (0, 0, 0.09), _c(0.5, 0.75, 0.95, 0.7)),
                          Part("cylinder", (0.014, 0.01), (0, 0, 0.19), _c(0.1, 0.3, 0.8))), 0.032),
    Item("sponge", (Part("box", (0.045, 0.03, 0.012), (0, 0, 0.012), _c(0.95, 0.85, 0.25)),
                    Part("box", (0.045, 0.03, 0.005), (0, 0, 0.029), _c(0.1, 0.55, 0.2))), 0.055),
    Item("eraser", (Part("box", (0.025, 0.012, 0.008), (0, 0, 0.008), _c(0.95, 0.6, 0.7)),), 0.03),
    Item("glue_stick", (Part("cylinder", (0.012, 0.045), (0, 0, 0.045), _c(0.95, 0.95, 0.95), texture="label"),
                        Part("cylinder", (0.0125, 0.012), (0, 0, 0.1), _c(0.9, 0.4, 0.1))), 0.015),
    Item("bowl", (Part("cylinder", (0.06, 0.008), (0, 0, 0.008), _c(0.3, 0.6, 0.8)),
                  Part("ellipsoid", (0.065, 0.065, 0.03), (0, 0, 0.03), _c(0.3, 0.6, 0.8))), 0.066),
    Item("toy_car", (Part("box", (0.045, 0.022, 0.014), (0, 0, 0.024), _c(0.1, 0.7, 0.3)),
                     Part("box", (0.022, 0.02, 0.01), (-0.005, 0, 0.046), _c(0.6, 0.8, 0.95)),
                     Part("cylinder", (0.011, 0.026), (0, 0, 0.011), _c(0.05, 0.05, 0.05), (_PI2, 0, 0))), 0.055),
    Item("chess_board", (Part("box", (0.06, 0.06, 0.004), (0, 0, 0.004), _c(1, 1, 1), texture="chess"),), 0.085),
    Item("spoon", (Part("capsule", (0.005, 0.05), (0, 0, 0.005), _c(0.75, 0.75, 0.78), (0, _PI2, 0)),
                   Part("ellipsoid", (0.02, 0.014, 0.005), (0.065, 0, 0.005), _c(0.75, 0.75, 0.78))), 0.09),
    Item("candle", (Part("cylinder", (0.025, 0.04), (0, 0, 0.04), _c(0.98, 0.95, 0.85)),
                    Part("capsule", (0.002, 0.006), (0, 0, 0.087), _c(0.15, 0.1, 0.05))), 0.026),
    Item("tape_roll", (Part("cylinder", (0.04, 0.012), (0, 0, 0.012), _c(0.6, 0.45, 0.3)),
                       Part("cylinder", (0.022, 0.0125), (0, 0, 0.0125), _c(0.85, 0.8, 0.7))), 0.041),
)
