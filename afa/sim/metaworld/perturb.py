"""Out-of-domain scenes: lighting, table textures, distractor objects, camera offsets, and their mix.

A scene is a pure function of (domain, task, seed, rollout): rollout ``i`` of a policy trained with seed
``s`` on ``task`` meets the same scene whatever the PVR and pooling, so every policy compared at the same
(task, seed, rollout) is paired, while scenes differ across tasks and seeds. ``ScenePatcher`` changes the
live MuJoCo model at run time (no XML edits) and puts it back.

Domains (``DOMAINS``):

- ``id``: the training scene.
- ``lighting`` (the paper's ranges, ``LIGHTING_RANGES``): diffuse and specular colour, position and
  direction of the scene's three lights. MetaWorld's lights are directional, and MuJoCo ignores a
  directional light's position except for where shadows fall, so the paper's position range would change
  little (``LIGHT_SPOT``); in this domain they are spot lights, which the position moves.
- ``texture``: one of the 30 table textures of ``afa.sim.metaworld.textures``. Per task a fixed shuffle of the 30;
  seed ``s`` starts ``TEXTURE_SEED_STRIDE * s`` places further along it, so any 30 consecutive rollouts of
  a seed see all 30 textures, two seeds never see the same texture at the same rollout (for seeds less
  than 30 apart), and two seeds of 25 rollouts (the paper's grid has five) already cover all 30.
- ``distractors``: 1-4 purely visual objects on the table (``afa.sim.metaworld.distractors``).
- ``camera``: the camera moved by a few centimetres and turned by a few degrees (``CAMERA_SHIFT_M``,
  ``CAMERA_TURN_DEG``), the image kept upright.
- ``combined``: the ``lighting``, ``texture`` and ``distractors`` scenes of the same (task, seed, rollout)
  together, so a combined failure can be compared with each factor alone.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from afa.core.utils import stable_hash
from afa.sim.metaworld.config import TASKS
from afa.sim.metaworld.distractors import Distractor, Placed, sample_distractors

if TYPE_CHECKING:
    from afa.sim.metaworld.distractors import Keepout

__all__ = [
    "DOMAINS",
    "LIGHTING_RANGES",
    "LIGHT_SPOT",
    "TEXTURE_SEED_STRIDE",
    "CAMERA_SHIFT_M",
    "CAMERA_TURN_DEG",
    "TABLE_TEXTURE",
    "Scene",
    "sample_scene",
    "texture_of",
    "ScenePatcher",
]

DOMAINS: tuple[str, ...] = ("id", "lighting", "texture", "distractors", "camera", "combined")

#: Per-light sampling ranges of the lighting domain (the paper's; uniform, half-open [low, high)).
LIGHTING_RANGES: dict[str, tuple[tuple[float, float], ...]] = {
    "diffuse": ((0.3, 1.0),) * 3,  # r, g, b
    "specular": ((0.1, 0.5),) * 3,
    "pos": ((-2.0, 2.0), (-2.0, 2.0), (0.5, 3.0)),
    "dir": ((-1.0, 1.0), (-1.0, 1.0), (-1.0, 0.0)),  # z < 0: pointing down
}

#: The lights of a lighting scene are spot lights with this cone (degrees) and falloff exponent.
#: MetaWorld's three lights are directional: moving them over the paper's position range changes only
#: their shadows (mean absolute pixel difference 1.7 of 255 over 15 pairs of six positions, 64 px, shadows
#: on; 0.0 with shadows off); as spot lights with a 70-degree cone and exponent 2 the same moves change
#: 11.4 (every pair more than 4.3), while a light still covers the work area from most of the range
#: (MuJoCo's default cone, 45 degrees with exponent 10, lights only a patch of the table). Measured by
#: ``pytest tests/envs/test_perturb.py -k light_position -s``.
LIGHT_SPOT: dict[str, float] = {"cutoff": 70.0, "exponent": 2.0}

#: Places along a task's texture shuffle between consecutive seeds (coprime with 30, near 30 / golden
#: ratio squared: of the strides coprime with 30 it covers the most textures over 1-30 rollouts x 1-5 seeds).
TEXTURE_SEED_STRIDE = 11

#: Camera domain: each axis of the camera's position moves uniformly within +-3 cm, and the camera turns
#: within +-3 degrees about each of its axes (pan, tilt, roll). That is the scale of a fixed camera
#: bumped or re-mounted between sessions; it shifts the corner view by up to ~14 px of 224 (45-degree
#: field of view) while the work area stays in view, and the roll of at most 3 degrees keeps the image
#: upright (what is up in the world is up in the image).
CAMERA_SHIFT_M = 0.03
CAMERA_TURN_DEG = 3.0

#: The MuJoCo texture of the table top (material ``table_wood``).
TABLE_TEXTURE = "T_table"
N_LIGHTS = 3  # lights in MetaWorld's Sawyer scene (the headlight is left alone)

Rows = tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class Scene:
    """One perturbed scene. Light arrays are (n_lights, 3) tuples, or None when lights are unchanged.

    ``camera`` is (dx, dy, dz) in metres in the camera's parent frame then (pan, tilt, roll) in degrees
    about the camera's own y, x and z axes, or None; ``distractors`` the sampled distractors (placed on
    the table of each episode by the env).
    """

    domain: str
    task: str
    seed: int
    rollout: int
    light_diffuse: Rows | None = None
    light_specular: Rows | None = None
    light_pos: Rows | None = None
    light_dir: Rows | None = None
    texture: str | None = None
    camera: tuple[float, ...] | None = None
    distractors: tuple[Distractor, ...] = ()

    @property
    def lights_changed(self) -> bool:
        return self.light_diffuse is not None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (for the rollout table); distractors without their candidate positions."""
        return {
            "domain": self.domain,
            "task": self.task,
            "seed": self.seed,
            "rollout": self.rollout,
            "light_diffuse": _lists(self.light_diffuse),
            "light_specular": _lists(self.light_specular),
            "light_pos": _lists(self.light_pos),
            "light_dir": _lists(self.light_dir),
            "light_type": "spot" if self.lights_changed else None,
            "texture": self.texture,
            "camera": None if self.camera is None else list(self.camera),
            "distractors": [d.to_dict() for d in self.distractors],
        }


def _lists(a: tuple | None) -> list | None:
    return None if a is None else [list(r) for r in a]


def _uniform(rng: np.random.Generator, ranges: tuple[tuple[float, float], ...], n: int) -> Rows:
    lo = np.array([r[0] for r in ranges])
    hi = np.array([r[1] for r in ranges])
    x = lo + (hi - lo) * rng.random((n, len(ranges)))  # [lo, hi)
    return tuple(tuple(float(v) for v in row) for row in x)


def _rng(domain: str, task: str, seed: int, rollout: int) -> np.random.Generator:
    return np.random.default_rng([stable_hash("scene", domain, task), seed, rollout])


def texture_of(task: str, seed: int, rollout: int, stream: str = "texture") -> str:
    """The table texture of a texture scene (see the module docstring for the guarantees)."""
    from afa.sim.metaworld.textures import TEXTURES

    names = list(TEXTURES)
    order = np.random.default_rng(stable_hash("texture-order", stream, task)).permutation(len(names))
    return names[int(order[(rollout + TEXTURE_SEED_STRIDE * seed) % len(names)])]


def sample_scene(domain: str, task: str, seed: int, rollout: int) -> Scene:
    """The scene of rollout ``rollout`` of the policies trained with ``seed`` on ``task``, in ``domain``.

    A pure function of its arguments; every policy compared at the same (task, seed, rollout) gets it.
    """
    if domain not in DOMAINS:
        raise ValueError(f"unknown domain {domain!r}; valid domains: {', '.join(DOMAINS)}")
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(TASKS)}")
    for name, v in (("seed", seed), ("rollout", rollout)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must be an int >= 0, got {v!r}")
    seed, rollout = int(seed), int(rollout)
    base = Scene(domain, task, seed, rollout)
    if domain == "id":
        return base
    if domain == "lighting":
        rng = _rng(domain, task, seed, rollout)
        return replace(
            base,
            light_diffuse=_uniform(rng, LIGHTING_RANGES["diffuse"], N_LIGHTS),
            light_specular=_uniform(rng, LIGHTING_RANGES["specular"], N_LIGHTS),
            light_pos=_uniform(rng, LIGHTING_RANGES["pos"], N_LIGHTS),
            light_dir=_uniform(rng, LIGHTING_RANGES["dir"], N_LIGHTS),
        )
    if domain == "texture":
        return replace(base, texture=texture_of(task, seed, rollout))
    if domain == "distractors":
        return replace(base, distractors=sample_distractors(_rng(domain, task, seed, rollout)))
    if domain == "camera":
        rng = _rng(domain, task, seed, rollout)
        shift = rng.uniform(-CAMERA_SHIFT_M, CAMERA_SHIFT_M, 3)
        turn = rng.uniform(-CAMERA_TURN_DEG, CAMERA_TURN_DEG, 3)
        return replace(base, camera=tuple(float(v) for v in np.concatenate([shift, turn])))
    # combined: the three single-factor scenes of the same key, together
    parts = [sample_scene(d, task, seed, rollout) for d in ("lighting", "texture", "distractors")]
    return replace(
        parts[0],
        domain=domain,
        texture=parts[1].texture,
        distractors=parts[2].distractors,
    )


def _axis_quat(axis: np.ndarray, deg: float) -> np.ndarray:
    h = np.deg2rad(deg) / 2
    return np.concatenate([[np.cos(h)], np.sin(h) * axis])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])  # fmt: skip


def turned_quat(quat: np.ndarray, pan: float, tilt: float, roll: float) -> np.ndarray:
    """``quat`` turned by pan (about its own y), tilt (own x) and roll (own z, the optical axis), degrees."""
    q = np.asarray(quat, dtype=np.float64)
    for axis, deg in ((np.array([0.0, 1.0, 0.0]), pan), (np.array([1.0, 0.0, 0.0]), tilt),
                      (np.array([0.0, 0.0, 1.0]), roll)):  # fmt: skip
        q = _quat_mul(q, _axis_quat(axis, deg))
    return q / np.linalg.norm(q)


class ScenePatcher:
    """Applies scenes to one env's live model and restores its lights, table texture and camera."""

    _LIGHT_KEYS = ("diffuse", "specular", "pos", "dir", "directional", "cutoff", "exponent")

    def __init__(self, env: Any) -> None:  # a VisuomotorEnv (not imported: it imports this module)
        import mujoco

        self.env = env
        m = env.model
        if m.nlight < N_LIGHTS:
            raise RuntimeError(f"expected {N_LIGHTS} lights in the scene, found {m.nlight}")
        self._orig_lights = {k: getattr(m, f"light_{k}").copy() for k in self._LIGHT_KEYS}
        self.tex_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXTURE, TABLE_TEXTURE)
        if self.tex_id < 0:
            raise RuntimeError(f"texture {TABLE_TEXTURE!r} not found in the {env.cfg.task} model")
        self.tex_h, self.tex_w = int(m.tex_height[self.tex_id]), int(m.tex_width[self.tex_id])
        self.tex_nc = int(m.tex_nchannel[self.tex_id])
        adr = int(m.tex_adr[self.tex_id])
        self._tex_slice = slice(adr, adr + self.tex_h * self.tex_w * self.tex_nc)
        self._orig_tex = m.tex_data[self._tex_slice].copy()
        self.cam_id = env.camera_id
        self._orig_cam = m.cam_pos[self.cam_id].copy(), m.cam_quat[self.cam_id].copy()
        self._lights_changed = False
        self._texture_changed = False
        self._camera_changed = False
        self.distractors: tuple[Distractor, ...] = ()
        self.placed: tuple[Placed, ...] = ()

    def apply(self, scene: Scene) -> None:
        """Restore, then apply ``scene`` (so scenes never stack)."""
        self.restore()
        m = self.env.model
        if scene.lights_changed:
            for key in ("diffuse", "specular", "pos"):
                getattr(m, f"light_{key}")[:N_LIGHTS] = np.asarray(getattr(scene, f"light_{key}"))
            d = np.asarray(scene.light_dir, dtype=np.float64)
            n = np.linalg.norm(d, axis=1, keepdims=True)
            m.light_dir[:N_LIGHTS] = np.where(n > 1e-9, d / np.maximum(n, 1e-9), [0.0, 0.0, -1.0])
            m.light_directional[:N_LIGHTS] = 0
            m.light_cutoff[:N_LIGHTS] = LIGHT_SPOT["cutoff"]
            m.light_exponent[:N_LIGHTS] = LIGHT_SPOT["exponent"]
            self._lights_changed = True
            self.env.set_shadows(True)  # shadows are most of a lighting change
        if scene.texture is not None:
            from afa.sim.metaworld.textures import make_texture

            tex = make_texture(scene.texture, (self.tex_h, self.tex_w))
            if self.tex_nc != 3:
                raise RuntimeError(f"{TABLE_TEXTURE} has {self.tex_nc} channels; expected 3")
            m.tex_data[self._tex_slice] = tex.reshape(-1)
            self._texture_changed = True
            self._upload()
        if scene.camera is not None:
            pos, quat = self._orig_cam
            m.cam_pos[self.cam_id] = pos + np.asarray(scene.camera[:3])
            m.cam_quat[self.cam_id] = turned_quat(quat, *scene.camera[3:])
            self._camera_changed = True
        self._forward()
        if scene.distractors:
            self.distractors = scene.distractors
            if self.env.keepout is not None and self.env.steps == 0:  # right after a reset: place now
                self.place(self.env.keepout)

    def place(self, keepout: Keepout | None) -> None:
        """Place the scene's distractors for the episode whose reset gave ``keepout`` (the simulator must
        still be in that reset state: the camera's view is checked by ray casts against it)."""
        from afa.sim.metaworld.distractors import place_distractors

        if keepout is None or not self.distractors:
            self.placed = ()
            return
        self.placed = place_distractors(self.distractors, keepout, self.env.camera_sees)

    def restore(self) -> None:
        m = self.env.model
        changed = self._lights_changed or self._camera_changed
        if self._lights_changed:
            for key, val in self._orig_lights.items():
                getattr(m, f"light_{key}")[:] = val
            self._lights_changed = False
            self.env.set_shadows(self.env.cfg.shadows)
        if self._texture_changed:
            m.tex_data[self._tex_slice] = self._orig_tex
            self._texture_changed = False
            self._upload()
        if self._camera_changed:
            m.cam_pos[self.cam_id], m.cam_quat[self.cam_id] = self._orig_cam
            self._camera_changed = False
        self.distractors, self.placed = (), ()
        if changed:
            self._forward()

    def _forward(self) -> None:
        import mujoco

        # light_pos / light_dir / cam_pos / cam_quat reach data.light_x* / cam_x* only through mj_camlight
        # (part of mj_forward and mj_step); it reads body poses, which reset and step have computed, and
        # writes nothing the physics reads.
        mujoco.mj_camlight(self.env.model, self.env.data)

    def _upload(self) -> None:
        import mujoco

        r = self.env.renderer
        if r._gl_context is not None:
            r._gl_context.make_current()
        mujoco.mjr_uploadTexture(self.env.model, r._mjr_context, self.tex_id)
