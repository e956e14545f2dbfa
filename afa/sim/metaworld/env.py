"""A MetaWorld v3 task seen through one camera: upright images, proprioception, a scripted expert.

The goal-observable MetaWorld env runs the physics and drives the scripted expert; a policy only ever
sees ``Obs.image`` and ``Obs.proprio`` (hand xyz + gripper opening). One ``mujoco.Renderer`` per env is
reused for every frame; image and segmentation come from the same scene update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from afa.sim.gl import (
    GLBackendError,
    check_display,
    ensure_gl_backend,
    gl_error_message,
    preload_torchvision,
)

ensure_gl_backend()  # before mujoco is imported
preload_torchvision()  # before any GL context: a later import segfaults

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from afa.sim.metaworld.config import UPSIDE_DOWN_CAMERAS, EnvConfig, layout_seed  # noqa: E402
from afa.sim.metaworld.masks import fixture_geoms, geom_labels, labels_from_segmentation  # noqa: E402

if TYPE_CHECKING:
    from afa.sim.metaworld.distractors import Keepout, Placed
    from afa.sim.metaworld.perturb import Scene

__all__ = ["Obs", "VisuomotorEnv", "expert_policy_class"]

#: MetaWorld's per-episode cap; we lift it so long evaluation horizons never hit its exception.
_MAX_PATH_LENGTH = 10**9
SHADOW_MAP_SIZE = 2048


@dataclass
class Obs:
    """What a policy may see. ``mask`` is filled only by envs built with ``masks=True``."""

    image: np.ndarray  # (H, W, 3) uint8, upright
    proprio: np.ndarray  # (4,) float32: hand xyz, gripper opening
    mask: np.ndarray | None = None  # (H, W) uint8 labels 0 scene, 1 robot, 2 object
    distractors: np.ndarray | None = None  # (H, W) bool: distractor pixels (labelled scene in ``mask``)


def expert_policy_class(task: str) -> type:
    """The scripted MetaWorld policy class for ``task`` (e.g. ``SawyerBoxCloseV3Policy``)."""
    import metaworld.policies as policies

    special = {"peg-insert-side-v3": "SawyerPegInsertionSideV3Policy"}
    name = special.get(task) or "Sawyer" + "".join(p.capitalize() for p in task.split("-")) + "Policy"
    return getattr(policies, name)


class VisuomotorEnv:
    """One MetaWorld task rendered by one camera.

    Args:
        cfg: the task, camera and render quality.
        masks: also render the simulator's segmentation into ``Obs.mask`` at every reset/step.
    """

    def __init__(self, cfg: EnvConfig, masks: bool = False) -> None:
        from metaworld.env_dict import ALL_V3_ENVIRONMENTS_GOAL_OBSERVABLE

        self.cfg = cfg
        self.masks = masks
        self._env = ALL_V3_ENVIRONMENTS_GOAL_OBSERVABLE[f"{cfg.task}-goal-observable"]()
        self._env.max_path_length = _MAX_PATH_LENGTH
        self.model: mujoco.MjModel = self._env.model
        self.data: mujoco.MjData = self._env.data
        self._expert = expert_policy_class(cfg.task)()
        self._camera = self.model.camera(cfg.camera).id
        self._upside_down = cfg.camera in UPSIDE_DOWN_CAMERAS
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0  # hide goal-site markers
        self._geom_labels = geom_labels(self.model, cfg.task)
        self._fixture_geoms = fixture_geoms(self.model)  # objects and fixtures: distractors keep out
        self._visible_groups = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)  # MuJoCo draws groups 0-2
        self.model.vis.quality.offsamples = 4 if cfg.multisample else 0
        # MetaWorld asks for a 4096^2 shadow map; 2048^2 looks the same at <= 480 px and halves the cost
        # of a shadowed frame on a CPU renderer.
        self.model.vis.quality.shadowsize = min(int(self.model.vis.quality.shadowsize), SHADOW_MAP_SIZE)
        self._renderer: mujoco.Renderer | None = None
        self._shadows = cfg.shadows
        self._patcher: Any = None
        self._raw_obs: np.ndarray | None = None
        self.keepout: Keepout | None = None  # what distractors avoid in the current episode (set by reset)
        self.split: str | None = None
        self.index: int | None = None
        self.steps = 0

    # ------------------------------------------------------------------ rendering
    @property
    def renderer(self) -> mujoco.Renderer:
        """The env's one renderer, created on first use (raises GLBackendError if GL is unusable)."""
        if self._renderer is None:
            size = self.cfg.image_size
            check_display()
            try:
                self._renderer = mujoco.Renderer(self.model, size, size)
            except Exception as e:  # FatalError, RuntimeError, ImportError from PyOpenGL ...
                raise GLBackendError(gl_error_message(e)) from e
            self._apply_quality_flags()
        return self._renderer

    def set_shadows(self, on: bool) -> None:
        """Shadows and reflections on or off for the following renders."""
        self._shadows = bool(on)
        if self._renderer is not None:
            self._apply_quality_flags()

    def _apply_quality_flags(self) -> None:
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self._shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self._shadows

    def _upright(self, a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a[::-1, ::-1]) if self._upside_down else a

    @property
    def camera_id(self) -> int:
        """MuJoCo id of the env's camera."""
        return int(self._camera)

    @property
    def distractors(self) -> tuple[Placed, ...]:
        """The distractors drawn in the current episode (empty unless a distractor scene is applied)."""
        return () if self._patcher is None else self._patcher.placed

    def _render_frame(self, with_mask: bool) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        r = self.renderer
        r.update_scene(self.data, camera=self._camera, scene_option=self._option)
        placed = self.distractors
        if placed:
            from afa.sim.metaworld.distractors import add_to_scene

            add_to_scene(r.scene, placed)
        image = self._upright(r.render())
        mask = dmask = None
        if with_mask:
            r.enable_segmentation_rendering()
            try:
                seg = r.render()
            finally:
                r.disable_segmentation_rendering()
            mask = self._upright(labels_from_segmentation(seg, self._geom_labels))
            if placed:
                from afa.sim.metaworld.distractors import distractor_mask

                dmask = self._upright(distractor_mask(seg))
            else:
                dmask = np.zeros(mask.shape, dtype=bool)
        return image, mask, dmask

    def render(self) -> np.ndarray:
        """The current frame, (H, W, 3) uint8, upright."""
        return self._render_frame(False)[0]

    def segmentation(self) -> np.ndarray:
        """Simulator mask of the current frame, (H, W) uint8: 0 scene, 1 robot, 2 object."""
        return self.render_with_mask()[1]

    def render_with_mask(self) -> tuple[np.ndarray, np.ndarray]:
        """Image and mask of the current frame from one scene update (distractors are labelled scene)."""
        image, mask, _ = self._render_frame(True)
        assert mask is not None
        return image, mask

    def render_with_masks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Image, mask and (H, W) bool distractor mask of the current frame from one scene update."""
        image, mask, dmask = self._render_frame(True)
        assert mask is not None and dmask is not None
        return image, mask, dmask

    def distractor_mask(self) -> np.ndarray:
        """(H, W) bool: pixels of the current frame showing a distractor (label 0 in ``segmentation``)."""
        return self.render_with_masks()[2]

    # ------------------------------------------------------------------ episodes
    @staticmethod
    def layout_seed(task: str, split: str, index: int) -> int:
        return layout_seed(task, split, index)

    def reset(self, split: str, index: int) -> Obs:
        """Start episode ``index`` of ``split``; its object layout depends only on (task, split, index)."""
        seed = layout_seed(self.cfg.task, split, index)
        env = self._env
        # A fresh simulator state, so that nothing of the previous episode (warm starts, contacts) leaks.
        mujoco.mj_resetData(self.model, self.data)
        # MetaWorld draws the layout from env.np_random when seeded_rand_vec is on; its own rejection loops
        # (e.g. goal too close to the object) then redraw from the same generator.
        env.np_random = np.random.Generator(np.random.PCG64(seed))
        env._freeze_rand_vec = False
        env.seeded_rand_vec = True
        try:
            raw, _ = env.reset()
        finally:
            env._freeze_rand_vec = True
        self.layout = np.array(env._last_rand_vec, dtype=np.float64)
        self.split, self.index, self.steps = split, int(index), 0
        self._raw_obs = raw
        self.keepout = self._keepout(raw)
        if self._patcher is not None:
            self._patcher.place(self.keepout)  # distractors avoid this episode's objects and path
        return self._obs()

    def camera_sees(self, point: np.ndarray) -> bool:
        """Whether the segment from the camera to a world point crosses no visible geom (groups 0-2)."""
        d = self.data
        origin = d.cam_xpos[self._camera].astype(np.float64)
        vec = np.asarray(point, dtype=np.float64) - origin
        hit = np.array([-1], dtype=np.int32)
        dist = mujoco.mj_ray(self.model, d, origin, vec, self._visible_groups, 1, -1, hit)
        return bool(dist < 0 or dist >= 1.0 - 1e-6)  # dist is in units of |vec|

    def _keepout(self, raw: np.ndarray) -> Keepout:
        """Task objects and fixtures, goal, robot path and lines of sight at reset, for placing distractors."""
        from afa.sim.metaworld.distractors import keepout_from_state

        m, d = self.model, self.data
        points = [raw[0:3], raw[4:7]]
        if np.any(raw[11:14] != 0):  # a second object (MetaWorld pads the slot with zeros otherwise)
            points.append(raw[11:14])
        points.append(raw[36:39])  # the goal
        return keepout_from_state(
            self._fixture_geoms, d.geom_xpos, d.geom_xmat, m.geom_aabb,
            np.asarray(points), d.cam_xpos[self._camera], d.cam_xmat[self._camera], float(m.cam_fovy[self._camera]),
        )  # fmt: skip

    def step(self, action: np.ndarray) -> tuple[Obs, bool]:
        """Apply ``action`` (4,) in [-1, 1]; returns the next observation and whether the task is solved."""
        if self._raw_obs is None:
            raise RuntimeError("call reset(split, index) before step()")
        action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        raw, _, _, _, info = self._env.step(action)
        self._raw_obs = raw
        self.steps += 1
        return self._obs(), bool(info["success"])

    def expert_action(self) -> np.ndarray:
        """The scripted expert's action (4,) float32 in [-1, 1], computed from the privileged state."""
        if self._raw_obs is None:
            raise RuntimeError("call reset(split, index) before expert_action()")
        a = self._expert.get_action(self._raw_obs)
        return np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)

    def proprio(self) -> np.ndarray:
        assert self._raw_obs is not None
        return np.asarray(self._raw_obs[:4], dtype=np.float32)

    def object_pixel(self) -> tuple[float, float]:
        """(x, y) pixel of the object of interest in the upright image, or (nan, nan) if it is off-screen.

        MetaWorld's observation holds the first object's position at [4:7]; it is projected through the
        camera's pinhole model (the camera looks down its -z axis, y up), turned like the image.
        """
        assert self._raw_obs is not None
        size = self.cfg.image_size
        cam = self.model.camera(self.cfg.camera).id
        rel = np.asarray(self._raw_obs[4:7], dtype=np.float64) - self.data.cam_xpos[cam]
        xc = self.data.cam_xmat[cam].reshape(3, 3).T @ rel
        if not xc[2] < 0:
            return (math.nan, math.nan)
        f = 0.5 * size / math.tan(math.radians(float(self.model.cam_fovy[cam])) / 2)
        u, v = size / 2 + f * xc[0] / -xc[2], size / 2 - f * xc[1] / -xc[2]
        if self.cfg.camera in UPSIDE_DOWN_CAMERAS:  # rendered upside down, turned upright
            u, v = size - u, size - v
        return (float(u), float(v)) if 0 <= u < size and 0 <= v < size else (math.nan, math.nan)

    def _obs(self) -> Obs:
        image, mask, dmask = self._render_frame(self.masks)
        return Obs(image=image, proprio=self.proprio(), mask=mask, distractors=dmask)

    # ------------------------------------------------------------------ perturbations
    def apply_scene(self, scene: Scene) -> None:
        """Apply an out-of-domain scene (lights, table texture, camera, distractors); undone by
        ``restore_scene``. Distractors are placed for the current episode and again at every reset."""
        from afa.sim.metaworld.perturb import ScenePatcher

        if self._patcher is None:
            self._patcher = ScenePatcher(self)
        self._patcher.apply(scene)

    def restore_scene(self) -> None:
        """Put back the original lights, table texture and camera, and remove the distractors."""
        if self._patcher is not None:
            self._patcher.restore()

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Release the renderer's GL context and the MetaWorld env (EGL complains at exit otherwise)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._env is not None:
            self._env.close()
            self._env = None

    def __enter__(self) -> VisuomotorEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # a safety net; close() explicitly
        try:
            self.close()
        except Exception:
            pass
