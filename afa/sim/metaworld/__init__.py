"""MetaWorld environments for visuomotor learning: rendering, layouts, perturbations, simulator masks.

Importing this package does not import MetaWorld or MuJoCo (the workflow validates names at start-up);
``VisuomotorEnv`` and the ``perturb`` / ``textures`` modules load them on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from afa.sim.gl import ensure_gl_backend
from afa.sim.metaworld.config import (
    CAMERAS,
    MASK_LABELS,
    SPLITS,
    TASKS,
    EnvConfig,
    eval_layout_index,
    layout_seed,
)
from afa.sim.metaworld.perturb import DOMAINS, Scene, sample_scene

ensure_gl_backend()  # MUJOCO_GL=egl unless set: must happen before anything imports mujoco

if TYPE_CHECKING:
    from afa.sim.metaworld.env import Obs, VisuomotorEnv

__all__ = ["DOMAINS", "Scene", "sample_scene", "TASKS", "CAMERAS", "SPLITS", "MASK_LABELS", "EnvConfig", "layout_seed", "eval_layout_index", "VisuomotorEnv", "Obs"]


def __getattr__(name: str) -> Any:
    if name in ("VisuomotorEnv", "Obs"):
        from afa.sim.metaworld import env

        return getattr(env, name)
    raise AttributeError(f"module 'afa.sim.metaworld' has no attribute {name!r}")
