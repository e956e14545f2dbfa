"""The paper's out-of-domain scenes: randomised lighting and table textures, applied at run time.

A scene is a pure function of (domain, index): rollout ``i`` of domain ``d`` sees the same scene for
every policy. ``ScenePatcher`` changes the live MuJoCo model (no XML edits) and puts it back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from afa.utils import stable_hash

if TYPE_CHECKING:
    from afa.envs.metaworld_env import VisuomotorEnv

__all__ = ["DOMAINS", "LIGHTING_RANGES", "TABLE_TEXTURE", "Scene", "sample_scene", "ScenePatcher"]

DOMAINS: tuple[str, ...] = ("id", "lighting", "texture")

#: Per-light sampling ranges of the lighting domain (uniform; half-open [low, high)).
LIGHTING_RANGES: dict[str, tuple[tuple[float, float], ...]] = {
    "diffuse": ((0.3, 1.0),) * 3,  # r, g, b
    "specular": ((0.1, 0.5),) * 3,
    "pos": ((-2.0, 2.0), (-2.0, 2.0), (0.5, 3.0)),
    "dir": ((-1.0, 1.0), (-1.0, 1.0), (-1.0, 0.0)),  # z < 0: pointing down
}

#: The MuJoCo texture of the table top (material ``table_wood``).
TABLE_TEXTURE = "T_table"
N_LIGHTS = 3  # lights in MetaWorld's Sawyer scene (the headlight is left alone)


@dataclass(frozen=True)
class Scene:
    """One perturbed scene. Light arrays are (n_lights, 3) tuples, or None when lights are unchanged."""

    domain: str
    index: int
    light_diffuse: tuple[tuple[float, ...], ...] | None = None
    light_specular: tuple[tuple[float, ...], ...] | None = None
    light_pos: tuple[tuple[float, ...], ...] | None = None
    light_dir: tuple[tuple[float, ...], ...] | None = None
    texture: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (for the rollout table)."""
        return {
            "domain": self.domain,
            "index": self.index,
            "light_diffuse": _lists(self.light_diffuse),
            "light_specular": _lists(self.light_specular),
            "light_pos": _lists(self.light_pos),
            "light_dir": _lists(self.light_dir),
            "texture": self.texture,
        }


def _lists(a: tuple | None) -> list | None:
    return None if a is None else [list(r) for r in a]


def _uniform(rng: np.random.Generator, ranges: tuple[tuple[float, float], ...], n: int) -> tuple:
    lo = np.array([r[0] for r in ranges])
    hi = np.array([r[1] for r in ranges])
    x = lo + (hi - lo) * rng.random((n, len(ranges)))  # [lo, hi)
    return tuple(tuple(float(v) for v in row) for row in x)


def sample_scene(domain: str, index: int) -> Scene:
    """The scene of rollout ``index`` in ``domain``; a pure function of its arguments.

    ``texture`` scenes walk through a fixed shuffle of the 30 textures, so any 30 consecutive indices
    cover all of them.
    """
    if domain not in DOMAINS:
        raise ValueError(f"unknown domain {domain!r}; valid domains: {', '.join(DOMAINS)}")
    index = int(index)
    if domain == "id":
        return Scene(domain, index)
    rng = np.random.default_rng([stable_hash("scene", domain), index])
    if domain == "lighting":
        return Scene(
            domain,
            index,
            light_diffuse=_uniform(rng, LIGHTING_RANGES["diffuse"], N_LIGHTS),
            light_specular=_uniform(rng, LIGHTING_RANGES["specular"], N_LIGHTS),
            light_pos=_uniform(rng, LIGHTING_RANGES["pos"], N_LIGHTS),
            light_dir=_uniform(rng, LIGHTING_RANGES["dir"], N_LIGHTS),
        )
    from afa.envs.textures import TEXTURES

    names = list(TEXTURES)
    order = np.random.default_rng(stable_hash("texture-order")).permutation(len(names))
    return Scene(domain, index, texture=names[int(order[index % len(names)])])


class ScenePatcher:
    """Applies scenes to one env's live model and restores the original lights and table texture."""

    def __init__(self, env: VisuomotorEnv) -> None:
        import mujoco

        self.env = env
        m = env.model
        if m.nlight < N_LIGHTS:
            raise RuntimeError(f"expected {N_LIGHTS} lights in the scene, found {m.nlight}")
        self._orig_lights = {
            k: getattr(m, f"light_{k}").copy() for k in ("diffuse", "specular", "pos", "dir")
        }
        self.tex_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXTURE, TABLE_TEXTURE)
        if self.tex_id < 0:
            raise RuntimeError(f"texture {TABLE_TEXTURE!r} not found in the {env.cfg.task} model")
        self.tex_h, self.tex_w = int(m.tex_height[self.tex_id]), int(m.tex_width[self.tex_id])
        self.tex_nc = int(m.tex_nchannel[self.tex_id])
        adr = int(m.tex_adr[self.tex_id])
        self._tex_slice = slice(adr, adr + self.tex_h * self.tex_w * self.tex_nc)
        self._orig_tex = m.tex_data[self._tex_slice].copy()
        self._lights_changed = False
        self._texture_changed = False

    def apply(self, scene: Scene) -> None:
        """Restore, then apply ``scene`` (so scenes never stack)."""
        self.restore()
        m = self.env.model
        if scene.light_diffuse is not None:
            for key in ("diffuse", "specular", "pos", "dir"):
                val = getattr(scene, f"light_{key}")
                if val is not None:
                    getattr(m, f"light_{key}")[:N_LIGHTS] = np.asarray(val)
            self._lights_changed = True
            self.env.set_shadows(True)  # shadows are most of a lighting change
            self._forward()
        if scene.texture is not None:
            from afa.envs.textures import make_texture

            tex = make_texture(scene.texture, (self.tex_h, self.tex_w))
            if self.tex_nc != 3:
                raise RuntimeError(f"{TABLE_TEXTURE} has {self.tex_nc} channels; expected 3")
            m.tex_data[self._tex_slice] = tex.reshape(-1)
            self._texture_changed = True
            self._upload()

    def restore(self) -> None:
        m = self.env.model
        if self._lights_changed:
            for key, val in self._orig_lights.items():
                getattr(m, f"light_{key}")[:] = val
            self._lights_changed = False
            self.env.set_shadows(self.env.cfg.shadows)
            self._forward()
        if self._texture_changed:
            m.tex_data[self._tex_slice] = self._orig_tex
            self._texture_changed = False
            self._upload()

    def _forward(self) -> None:
        import mujoco

        # light_pos / light_dir reach data.light_xpos / light_xdir only through kinematics
        mujoco.mj_kinematics(self.env.model, self.env.data)

    def _upload(self) -> None:
        import mujoco

        r = self.env.renderer
        if r._gl_context is not None:
            r._gl_context.make_current()
        mujoco.mjr_uploadTexture(self.env.model, r._mjr_context, self.tex_id)
