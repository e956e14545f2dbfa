"""The twin's MuJoCo model: the SO-101 follower on a table with the box, the can, two cameras and the items.

Built once per process with ``mujoco.MjSpec`` (``build_model``) and reused for every scene: a layout
(``afa.sim.so101.layout``) moves the box, the items and the light in the compiled model
(``apply_layout``), so a rollout costs no recompilation.

- Table: top at z = 0 (the arm's base stands on it), 0.9 x 0.9 m, a wood-like colour; floor below.
- Box: a 4 cm blue cube (freejoint, 30 g); the fingertip pads of the package's model are switched on
  (its ``jaw_pads`` option), since the gripper's convex-hull meshes pinch a box at single points.
- Can: a ring of ``CAN_SEGMENTS`` thin boxes around a disc, static, grey (a tin can).
- Cameras: ``top`` (the paper's ZED2i) mounted at the arm's right looking down ~45 degrees on the workspace,
  so the gripper does not hide the box at the grasp as a straight-down view did, and ``wrist`` on the gripper
  looking along the jaws (the SO-101's wrist camera).
- Lights: a key light (no shadows: shadows cost 3x the render time on a CPU, FACTS.md) and the headlight.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from afa.sim.so101.layout import (
    BOX_HALF,
    CAN_HEIGHT,
    CAN_INNER_RADIUS,
    CAN_WALL,
    CAN_XY,
    Layout,
)
from afa.sim.tabletop.scene import (
    HIDDEN_Z,
    add_floor_and_key_light,
    add_items,
    apply_items_and_light,
    configure_render,
    set_free_pose,
)

__all__ = ["CAMERAS", "CAN_SEGMENTS", "HIDDEN_Z", "build_model", "apply_layout", "geom_groups"]

CAMERAS: tuple[str, ...] = ("top", "wrist")
#: The jaws' collision meshes, cut into slabs across their length (``afa.sim.so101.assets.slab_hulls``).
JAW_MESHES: tuple[str, ...] = ("wrist_roll_follower_so101_v1", "moving_jaw_so101_v1")
#: Pad-box contacts (docs/twin.md "Contact"): rubber-like sliding friction 1.0; torsional friction 4 mm (a
#: pad's face ~16 x 14 mm pressed evenly resists a twist with a lever of 2/3 of its equivalent radius of 8.6 mm,
#: ~5.7 mm; 4 mm allows for uneven pressure); rolling 0.1 mm; condim 4 (normal, 2 sliding, torsional);
#: time constant 4 ms (twice the 2 ms step, the stiffest MuJoCo integrates stably) and critical damping.
PAD_FRICTION = (1.0, 1.0, 0.004, 0.0001, 0.0001)
PAD_SOLREF = (0.004, 1.0)
#: The top camera's mount (m), the point it looks at (the workspace's middle) and its vertical field of view (deg).
TOP_POS, TOP_TARGET, TOP_FOVY = (0.14, -0.50, 0.50), (0.12, 0.04, 0.0), 42.0
CAN_SEGMENTS = 16
_TABLE_HALF = (0.45, 0.45, 0.02)


def _add_can(world: Any, mujoco: Any) -> None:
    can = world.add_body(name="can", pos=[*CAN_XY, 0.0])
    grey = [0.62, 0.64, 0.66, 1]
    r = CAN_INNER_RADIUS + CAN_WALL / 2
    half_w = np.pi * r / CAN_SEGMENTS + 0.001
    for k in range(CAN_SEGMENTS):
        a = 2 * np.pi * k / CAN_SEGMENTS
        can.add_geom(name=f"can_wall{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[CAN_WALL / 2, half_w, CAN_HEIGHT / 2],
                     pos=[r * np.cos(a), r * np.sin(a), CAN_HEIGHT / 2], quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)],
                     rgba=grey, friction=[0.8, 0.005, 0.0001])
    can.add_geom(name="can_bottom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CAN_INNER_RADIUS + CAN_WALL, 0.002, 0],
                 pos=[0, 0, 0.002], rgba=grey)


def _rot(quat: Any) -> np.ndarray:
    import mujoco

    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(quat, np.float64))
    return r.reshape(3, 3)


def _split_jaw_hulls(spec: Any) -> None:
    """Replace each jaw's one convex-hull collision geom by the hulls of slabs across the jaw's length.

    The slabs are cut across the approach axis (the ``gripperframe`` site's x) as the jaws stand at the grasp
    (the moving jaw turned to ``GRASP_JAW_ANGLE``), in each mesh's own frame.
    """
    import mujoco

    from afa.sim.so101.assets import GRASP_JAW_ANGLE, assets_dir, read_stl, slab_hulls

    site = next(x for x in spec.sites if x.name == "gripperframe")
    approach = _rot(site.quat)[:, 0]  # in the gripper body's frame
    jaw_body = next(b for b in spec.bodies if b.name == "moving_jaw_so101_v1")
    c, s = np.cos(GRASP_JAW_ANGLE), np.sin(GRASP_JAW_ANGLE)
    in_jaw = (_rot(jaw_body.quat) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])).T @ approach
    for g in [g for g in spec.geoms if g.group == 3 and g.meshname in JAW_MESHES]:
        axis = _rot(g.quat).T @ (in_jaw if g.meshname == JAW_MESHES[1] else approach)
        body, pos, quat, name = g.parent, list(g.pos), list(g.quat), g.meshname
        v, f = read_stl(assets_dir() / "assets" / f"{name}.stl")
        g.delete()
        for k, pts in enumerate(slab_hulls(v, f, axis)):
            mesh = spec.add_mesh(name=f"{name}_slab{k}", uservert=pts.ravel().tolist())
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX
            body.add_geom(name=f"{name}_slab{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name, pos=pos,
                          quat=quat, group=3)


def _add_cameras(spec: Any, world: Any) -> None:
    import mujoco

    # the "top" camera, mounted 0.5 m up at the arm's right (-y), looking down ~45 degrees on the middle of the
    # workspace: the box stays in view under the jaws through the descent (straight down, the gripper hid it)
    look = np.asarray(TOP_TARGET) - np.asarray(TOP_POS)
    look /= np.linalg.norm(look)
    right = np.cross(look, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    q_top = np.zeros(4)
    mujoco.mju_mat2Quat(q_top, np.column_stack([right, np.cross(right, look), -look]).ravel())
    world.add_camera(name="top", pos=list(TOP_POS), quat=q_top.tolist(), fovy=TOP_FOVY)
    site = next(s for s in spec.sites if s.name == "gripperframe")
    q_site = np.asarray(site.quat, np.float64)
    r_site = np.zeros(9)
    mujoco.mju_quat2Mat(r_site, q_site)
    # in the site frame (+x out along the jaws, +z from the fixed towards the moving jaw): 8 cm behind the
    # fingertips, 3 cm outside the fixed jaw, looking along +x tilted 15 degrees towards the jaws' middle
    tilt = np.deg2rad(15.0)
    look = np.array([np.cos(tilt), 0.0, np.sin(tilt)])
    up = np.array([-np.sin(tilt), 0.0, np.cos(tilt)])
    cam = np.column_stack([np.cross(up, -look), up, -look])  # camera x, y, z (it looks along -z)
    q_cam, q = np.zeros(4), np.zeros(4)
    mujoco.mju_mat2Quat(q_cam, cam.ravel())
    mujoco.mju_mulQuat(q, q_site, q_cam)
    pos = np.asarray(site.pos) + r_site.reshape(3, 3) @ np.array([-0.08, 0.0, -0.03])
    gripper = next(b for b in spec.bodies if b.name == "gripper")
    gripper.add_camera(name="wrist", pos=pos.tolist(), quat=q.tolist(), fovy=70)


@functools.lru_cache(maxsize=2)
def build_model(decimated: bool = True) -> Any:
    """The compiled twin (cached per process; ``decimated=False`` draws the original meshes)."""
    import mujoco

    from afa.sim.so101.assets import arm_spec

    spec = arm_spec(decimated)
    spec.option.timestep = 0.002
    spec.option.noslip_iterations = 5
    configure_render(spec)
    for g in spec.geoms:  # the package's jaw_pads option: pads collide like every other geom
        if g.name in ("fixed_jaw_pad", "moving_jaw_pad"):
            g.contype, g.conaffinity = 1, 1
    world = spec.worldbody
    add_floor_and_key_light(world, 2.0, (0.1, 0.05, 1.5))
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(_TABLE_HALF),
                   pos=[0.1, 0.05, -_TABLE_HALF[2]], rgba=[0.72, 0.58, 0.42, 1])
    box = world.add_body(name="box", pos=[0.22, 0, BOX_HALF])
    box.add_freejoint(name="box")
    box.add_geom(name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[BOX_HALF] * 3, mass=0.03,
                 rgba=[0.1, 0.25, 0.85, 1], friction=[1.0, 0.005, 0.0001])
    for pad in ("fixed_jaw_pad", "moving_jaw_pad"):
        spec.add_pair(name=f"{pad}_box", geomname1=pad, geomname2="box", condim=4, friction=list(PAD_FRICTION),
                      solref=list(PAD_SOLREF))
    _split_jaw_hulls(spec)
    _add_can(world, mujoco)
    add_items(spec, world)
    _add_cameras(spec, world)
    return spec.compile()


def geom_groups(model: Any) -> dict[str, np.ndarray]:
    """Geom ids of the robot, the box, the can and the items (for masks)."""
    import mujoco

    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(model.ngeom)]
    body = model.geom_bodyid
    world_static = {"floor", "table"}
    robot = [i for i in range(model.ngeom) if body[i] != 0 and not names[i].startswith(("box", "can", "item"))
             and names[i] not in world_static]
    pick = {
        "robot": robot,
        "box": [i for i, n in enumerate(names) if n == "box"],
        "can": [i for i, n in enumerate(names) if n.startswith("can")],
        "items": [i for i, n in enumerate(names) if n.startswith("item")],
    }
    return {k: np.asarray(v, np.int64) for k, v in pick.items()}


def apply_layout(model: Any, data: Any, layout: Layout) -> None:
    """Put the box, the items and the light of ``layout`` into ``model``/``data`` (arm at home, at rest)."""
    import mujoco

    mujoco.mj_resetData(model, data)
    apply_items_and_light(model, layout)
    set_free_pose(model, data, "box", (*layout.box_xy, BOX_HALF), layout.box_yaw)
    mujoco.mj_forward(model, data)
