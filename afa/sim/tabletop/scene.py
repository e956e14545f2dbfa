"""Scene helpers every tabletop world's MuJoCo model uses: render settings, the floor, the key light, the 20
items (``afa.sim.tabletop.items``: static, no contacts, parked under the table until a layout places them)
and applying a layout's items, light and free-body poses to the compiled model.

A world's ``scene`` module builds its arm, task objects and cameras with ``mujoco.MjSpec`` and calls these.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["HIDDEN_Z", "configure_render", "add_floor_and_key_light", "add_items", "apply_items_and_light",
           "set_free_pose"]

HIDDEN_Z = -0.5  # items not in the scene stand under the table


def configure_render(spec: Any) -> None:
    """The headlight, no shadows (shadows cost 3x the render time on a CPU, FACTS.md), a 640 x 480 buffer."""
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    spec.visual.quality.shadowsize = 0
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 640, 480


def add_floor_and_key_light(world: Any, floor_half: float, light_pos: tuple[float, float, float]) -> None:
    """A grey floor 0.75 m below the table top and the key light (directional, straight down, no shadow)."""
    import mujoco

    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[floor_half, floor_half, 0.1],
                   pos=[0, 0, -0.75], rgba=[0.3, 0.3, 0.32, 1])
    world.add_light(name="key", pos=list(light_pos), dir=[0, 0, -1], diffuse=[0.8, 0.8, 0.8], castshadow=False,
                    directional=True)


def add_items(spec: Any, world: Any) -> None:
    """The 20 items as static bodies ``item{k}_{name}`` (geoms ``item{k}_{j}``, no contacts) below the table."""
    import mujoco

    from afa.sim.tabletop.items import ITEMS, TEXTURES

    for name, (builtin, rgb1, rgb2, _) in TEXTURES.items():
        spec.add_texture(name=f"tex_{name}", type=mujoco.mjtTexture.mjTEXTURE_CUBE,
                         builtin=getattr(mujoco.mjtBuiltin, f"mjBUILTIN_{builtin.upper()}"),
                         rgb1=list(rgb1), rgb2=list(rgb2), width=64, height=64)
        mat = spec.add_material(name=f"mat_{name}")
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"tex_{name}"
    for k, item in enumerate(ITEMS):
        body = world.add_body(name=f"item{k}_{item.name}", pos=[0, 0, HIDDEN_Z])
        for j, part in enumerate(item.parts):
            g = body.add_geom(name=f"item{k}_{j}", type=getattr(mujoco.mjtGeom, f"mjGEOM_{part.geom.upper()}"),
                              size=[*part.size, 0, 0][:3], pos=list(part.pos), rgba=list(part.rgba),
                              contype=0, conaffinity=0)
            g.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
            g.alt.euler = list(part.euler)
            if part.texture:
                g.material = f"mat_{part.texture}"


def apply_items_and_light(model: Any, layout: Any, key_gain: float = 1.0) -> None:
    """Park every item, place ``layout.items``, set the key light from ``layout.light`` (diffuse x ``key_gain``)."""
    from afa.sim.tabletop.items import ITEMS

    for k in range(len(ITEMS)):
        model.body(f"item{k}_{ITEMS[k].name}").pos[:] = (0, 0, HIDDEN_Z)
    for p in layout.items:
        b = model.body(f"item{p.item}_{ITEMS[p.item].name}")
        b.pos[:] = (p.x, p.y, 0.0)
        b.quat[:] = (np.cos(p.yaw / 2), 0, 0, np.sin(p.yaw / 2))
    key = model.light("key")
    key.dir[:] = layout.light.direction
    key.diffuse[:] = layout.light.diffuse if key_gain == 1.0 else key_gain * np.asarray(layout.light.diffuse)
    model.vis.headlight.ambient[:] = layout.light.ambient


def set_free_pose(model: Any, data: Any, joint: str, xyz: tuple[float, float, float], yaw: float) -> None:
    """A free joint's position and its yaw about +z (upright)."""
    adr = model.jnt_qposadr[model.joint(joint).id]
    data.qpos[adr : adr + 3] = xyz
    data.qpos[adr + 3 : adr + 7] = (np.cos(yaw / 2), 0, 0, np.sin(yaw / 2))
