"""The KUKA LBR iiwa 14's model: ``resources/kuka_iiwa/model.urdf`` (PyPI ``pybullet`` 3.2.7, BSD-3), loaded by MuJoCo.

The URDF and its meshes are committed unchanged (``resources/kuka_iiwa/LICENSES.md``: source, licence,
checksums). MuJoCo's URDF reader finds the meshes only when told where they are, so ``arm_spec`` puts a
``<mujoco><compiler meshdir=... discardvisual="false"/></mujoco>`` element right after the ``<robot>`` tag of
the text it reads, and names the unnamed visual and collision elements (the file stays as shipped). The result: 7 hinge joints ``lbr_iiwa_joint_1..7``, 8 links,
8 meshes (14,758 faces: cheap to draw, unlike the SO-101's 322,564).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

__all__ = ["JOINTS", "LINKS", "FLANGE_Z", "model_dir", "urdf_text", "arm_spec"]

#: The arm's joints in the URDF's order (the recorded ``observation.state`` / ``action`` names: ``{joint}.pos``).
JOINTS: tuple[str, ...] = tuple(f"lbr_iiwa_joint_{k}" for k in range(1, 8))
LINKS: tuple[str, ...] = tuple(f"lbr_iiwa_link_{k}" for k in range(1, 8))
#: The flange face on ``lbr_iiwa_link_7``'s z axis (m): the top of the link's mesh (0.017 + 0.028).
FLANGE_Z = 0.045


def model_dir() -> Path:
    """``resources/kuka_iiwa`` of the checkout (the URDF and its meshes, committed)."""
    d = Path(__file__).resolve().parents[3] / "resources" / "kuka_iiwa"
    if not (d / "model.urdf").is_file():
        raise FileNotFoundError(f"{d / 'model.urdf'} is missing: it is committed with the repository "
                                "(resources/kuka_iiwa/LICENSES.md says where it comes from)")
    return d


def urdf_text() -> str:
    """The URDF with MuJoCo's compiler element after the ``<robot>`` tag (mesh paths absolute)."""
    d = model_dir()
    text = (d / "model.urdf").read_text()
    element = (f'<mujoco><compiler meshdir="{d / "meshes"}/" discardvisual="false" balanceinertia="true"/>'
               "</mujoco>")
    out, n = re.subn(r"(<robot[^>]*>)", lambda m: m.group(1) + element, text, count=1)
    if n != 1:
        raise ValueError(f"{d / 'model.urdf'} has no <robot> tag")
    count = iter(range(10_000))  # the URDF's geoms are unnamed: MuJoCo would warn once for each
    return re.sub(r"<(visual|collision)>", lambda m: f'<{m.group(1)} name="{m.group(1)}{next(count)}">', out)


def arm_spec() -> Any:
    """``mujoco.MjSpec`` of the arm, its base link fixed at the world's origin."""
    import mujoco

    return mujoco.MjSpec.from_string(urdf_text())
