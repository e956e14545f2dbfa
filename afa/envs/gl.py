"""Headless OpenGL set-up and a helpful error when no backend works."""

from __future__ import annotations

import os

__all__ = ["ensure_gl_backend", "GLBackendError", "gl_error_message", "preload_torchvision"]


class GLBackendError(RuntimeError):
    """No usable OpenGL backend for MuJoCo's offscreen renderer."""


def ensure_gl_backend() -> str:
    """Default ``MUJOCO_GL`` to ``egl`` (headless) unless the user chose one; call before importing mujoco."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    return os.environ["MUJOCO_GL"]


def preload_torchvision() -> None:
    """Import torchvision (when installed) before any GL context exists.

    Importing torchvision after Mesa's EGL has rendered a frame kills the process with a segmentation
    fault (seen with torch 2.14.1 / torchvision 0.29.1 and Mesa 22.3 llvmpipe), and timm and
    transformers import torchvision. Importing it first makes the order of imports in a process that
    both renders and runs a vision model irrelevant.
    """
    import importlib.util

    if importlib.util.find_spec("torchvision") is not None:
        import torchvision  # noqa: F401


def gl_error_message(cause: BaseException) -> str:
    backend = os.environ.get("MUJOCO_GL", "<unset>")
    return (
        f"MuJoCo could not create an OpenGL context with MUJOCO_GL={backend} ({type(cause).__name__}: {cause}).\n"
        "Headless rendering needs one of:\n"
        "  MUJOCO_GL=egl     with EGL installed (Debian/Ubuntu: apt-get install libegl1; Mesa's llvmpipe "
        "works without a GPU)\n"
        "  MUJOCO_GL=osmesa  with OSMesa installed (Debian/Ubuntu: apt-get install libosmesa6)\n"
        "  MUJOCO_GL=glfw    only with a display (X11/Wayland).\n"
        "Set MUJOCO_GL before Python starts, e.g. `MUJOCO_GL=osmesa snakemake ...` (afa defaults it to egl "
        "when unset, but only if afa.envs is imported before mujoco itself)."
    )
