"""Headless OpenGL set-up and a helpful error when no backend works."""

from __future__ import annotations

import os

__all__ = [
    "BACKENDS",
    "ensure_gl_backend",
    "check_display",
    "GLBackendError",
    "gl_error_message",
    "preload_torchvision",
]

# The values of MUJOCO_GL that MuJoCo accepts.
BACKENDS = ("egl", "osmesa", "glfw")


class GLBackendError(RuntimeError):
    """No usable OpenGL backend for MuJoCo's offscreen renderer."""


def ensure_gl_backend() -> str:
    """Default ``MUJOCO_GL`` to ``egl`` (headless) unless the user chose one; call before importing mujoco."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    backend = os.environ["MUJOCO_GL"]
    if backend.lower() not in BACKENDS:  # mujoco's own import would fail with a bare RuntimeError
        raise GLBackendError(gl_error_message(ValueError(f"{backend!r} is not one of {', '.join(BACKENDS)}")))
    return backend


def check_display() -> None:
    """Raise GLBackendError when ``MUJOCO_GL=glfw`` has no display to open a window on.

    Called before a renderer is made: without a display mujoco's renderer fails half-built and its
    destructor adds an unrelated AttributeError after the real cause.
    """
    if os.environ.get("MUJOCO_GL", "").lower() == "glfw" and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise GLBackendError(gl_error_message(RuntimeError("glfw needs a display and DISPLAY is not set")))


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
        "when unset, but only if afa.sim.metaworld is imported before mujoco itself)."
    )
