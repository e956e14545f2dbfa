"""The pushing twin's MuJoCo model: the iiwa 14 on a table with a pusher at its flange, the block, the target
region, two cameras and the tabletop kit's 20 distractor items (``afa.sim.tabletop``).

Built once per process with ``mujoco.MjSpec`` (``build_model``) and reused for every scene: a layout
(``afa.sim.kuka.layout``) moves the block, the items and the light in the compiled model (``apply_layout``).

- Arm: the URDF's links and meshes (``afa.sim.kuka.assets``) on the table top at the origin. Each joint is
  driven by a position actuator (``KP``, ``KV``) and the links are gravity-compensated (MuJoCo's body
  ``gravcomp``, as the iiwa's own controller compensates its weight), so a joint target is reached without
  sag and an expert's target is a function of the state alone. The URDF's collision meshes are kept but do not
  collide (only the pusher touches the world; the links stay above the table in every pose the task needs).
- Pusher: a steel cylinder (``TOOL_RADIUS``, ``TOOL_LENGTH``) along the flange's axis; site ``tip`` at its end.
- Block: a 12 x 6 x 5 cm red box (freejoint, 0.3 kg); the target is a flat green rectangle of the block's
  footprint (drawn only).
- Cameras: ``top`` straight down over the workspace (the paper's top-down view), ``front`` across the table
  from the arm's far side, looking back at the workspace.
- Lights: a key light (no shadows, as in the SO-101 twin; its colour and direction those of the layout's
  ``Light``, its brightness scaled by ``KEY_GAIN``) and the headlight; the table is matte (no glare).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from afa.sim.kuka.assets import FLANGE_Z, JOINTS, LINKS
from afa.sim.kuka.layout import BLOCK_HALF, TARGET, Layout
from afa.sim.tabletop import scene as kit
from afa.sim.tabletop.scene import HIDDEN_Z

__all__ = ["CAMERAS", "HIDDEN_Z", "KEY_GAIN", "TOOL_RADIUS", "TOOL_LENGTH", "KP", "KV", "build_model", "apply_layout",
           "geom_groups", "look_at"]

CAMERAS: tuple[str, ...] = ("top", "front")
#: The key light's brightness on this table relative to the SO-101 twin's (``Light.diffuse`` x this): at 1 the
#: in-domain top frame saturated (65% of its channel values at 250 or more; 2% at 0.6 with the matte table).
KEY_GAIN = 0.6
TOOL_RADIUS = 0.012
TOOL_LENGTH = 0.12
#: Position gains (N m / rad) and damping (N m s / rad) of the joints' actuators, base to flange.
KP = (3000.0, 3000.0, 2000.0, 2000.0, 800.0, 800.0, 400.0)
KV = (300.0, 300.0, 150.0, 150.0, 50.0, 50.0, 20.0)
_TABLE_HALF = (0.6, 0.6, 0.02)
_TABLE_CENTRE = (0.45, 0.0)


def look_at(pos: np.ndarray, target: np.ndarray) -> list[float]:
    """MuJoCo's ``xyaxes`` of a camera at ``pos`` looking at ``target``, image up as near +z as it can be."""
    up = np.array([0.0, 0.0, 1.0])
    z = np.asarray(pos, np.float64) - np.asarray(target, np.float64)
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    return [*x, *np.cross(z, x)]


def _arm(spec: Any, mujoco: Any) -> None:
    """Actuators, gravity compensation, drawn-only links, the pusher."""
    for k, geom in enumerate(spec.geoms):
        geom.name = f"arm_geom{k}"  # the URDF's geoms are unnamed
        if geom.group == 0:  # the URDF's collision meshes: kept out of sight and out of contact
            geom.group, geom.contype, geom.conaffinity = 3, 0, 0
    for body in spec.bodies:
        if body.name in LINKS:
            body.gravcomp = 1.0
    for j in spec.joints:
        j.armature = 0.1
    for name, kp, kv in zip(JOINTS, KP, KV):
        a = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gaintype, a.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
        a.gainprm[0] = kp
        a.biasprm[0], a.biasprm[1], a.biasprm[2] = 0.0, -kp, -kv
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrlrange = next(j.range for j in spec.joints if j.name == name)
    flange = next(b for b in spec.bodies if b.name == LINKS[-1])
    flange.add_geom(name="tool_mount", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.01, 0],
                    pos=[0, 0, FLANGE_Z + 0.01], rgba=[0.2, 0.2, 0.22, 1], contype=0, conaffinity=0)
    flange.add_geom(name="pusher", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[TOOL_RADIUS, TOOL_LENGTH / 2, 0],
                    pos=[0, 0, FLANGE_Z + TOOL_LENGTH / 2], rgba=[0.75, 0.75, 0.78, 1], mass=0.2,
                    friction=[0.3, 0.005, 0.0001])
    flange.add_site(name="tip", pos=[0, 0, FLANGE_Z + TOOL_LENGTH], size=[0.005, 0, 0])


def _world(spec: Any, mujoco: Any) -> None:
    world = spec.worldbody
    kit.add_floor_and_key_light(world, 3.0, (0.5, 0.0, 2.0))
    spec.add_material(name="matte", specular=0.05, shininess=0.1)  # no glare from the lights above the camera
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(_TABLE_HALF), material="matte",
                   pos=[*_TABLE_CENTRE, -_TABLE_HALF[2]], rgba=[0.72, 0.58, 0.42, 1], friction=[0.5, 0.005, 0.0001])
    world.add_geom(name="target", type=mujoco.mjtGeom.mjGEOM_BOX, size=[BLOCK_HALF[0], BLOCK_HALF[1], 0.0005],
                   pos=[TARGET[0], TARGET[1], 0.0006], quat=[np.cos(TARGET[2] / 2), 0, 0, np.sin(TARGET[2] / 2)],
                   rgba=[0.2, 0.75, 0.3, 1], contype=0, conaffinity=0)
    block = world.add_body(name="block", pos=[TARGET[0], TARGET[1] + 0.2, BLOCK_HALF[2]])
    block.add_freejoint(name="block")
    block.add_geom(name="block", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(BLOCK_HALF), mass=0.3,
                   rgba=[0.85, 0.15, 0.1, 1], friction=[0.5, 0.005, 0.0001])
    # top-down: image up = away from the base (+x), image right = -y
    world.add_camera(name="top", pos=[TARGET[0] + 0.04, TARGET[1], 1.9], xyaxes=[0, -1, 0, 1, 0, 0], fovy=22)
    front = np.array([1.25, 0.45, 0.8])
    world.add_camera(name="front", pos=front.tolist(), xyaxes=look_at(front, np.array([0.42, 0.0, 0.15])), fovy=50)


@functools.lru_cache(maxsize=1)
def build_model() -> Any:
    """The compiled pushing twin (cached per process)."""
    import mujoco

    from afa.sim.kuka.assets import arm_spec

    spec = arm_spec()
    spec.option.timestep = 0.002
    kit.configure_render(spec)
    _arm(spec, mujoco)
    _world(spec, mujoco)
    kit.add_items(spec, spec.worldbody)
    return spec.compile()


def geom_groups(model: Any) -> dict[str, np.ndarray]:
    """Geom ids of the robot (links and pusher), the block, the target and the items (for masks)."""
    import mujoco

    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(model.ngeom)]
    pick = {
        "robot": [i for i, n in enumerate(names) if n.startswith(("arm_geom", "tool_mount", "pusher"))],
        "block": [i for i, n in enumerate(names) if n == "block"],
        "target": [i for i, n in enumerate(names) if n == "target"],
        "items": [i for i, n in enumerate(names) if n.startswith("item")],
    }
    return {k: np.asarray(v, np.int64) for k, v in pick.items()}


def apply_layout(model: Any, data: Any, layout: Layout) -> None:
    """Put the block, the items and the light of ``layout`` into ``model``/``data`` (arm at its zero pose)."""
    import mujoco

    mujoco.mj_resetData(model, data)
    kit.apply_items_and_light(model, layout, KEY_GAIN)
    kit.set_free_pose(model, data, "block", (layout.block_x, layout.block_y, BLOCK_HALF[2]), layout.block_yaw)
    mujoco.mj_forward(model, data)
