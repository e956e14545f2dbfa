"""Headless OpenGL set-up and a helpful error when no backend works."""

from __future__ import annotations

import os

from afa.sim.egl import SOURCE_VAR, EGLDeviceError, ensure_egl_device

__all__ = [
    "BACKENDS",
    "ensure_gl_backend",
    "check_display",
    "check_egl_device",
    "GLBackendError",
    "gl_error_message",
    "preload_torchvision",
]

# The values of MUJOCO_GL that MuJoCo accepts.
BACKENDS = ("egl", "osmesa", "glfw")


class GLBackendError(RuntimeError):
    """No usable OpenGL backend for MuJoCo's offscreen renderer."""


def ensure_gl_backend() -> str:
    """Default ``MUJOCO_GL`` to ``egl`` (headless) unless the user chose one, and with EGL render on the
    job's allocated GPU (``MUJOCO_EGL_DEVICE_ID``, ``afa.sim.egl``); call before importing mujoco."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    backend = os.environ["MUJOCO_GL"]
    if backend.lower() not in BACKENDS:  # mujoco's own import would fail with a bare RuntimeError
        raise GLBackendError(gl_error_message(ValueError(f"{backend!r} is not one of {', '.join(BACKENDS)}")))
    try:
        ensure_egl_device()
    except EGLDeviceError as e:
        raise GLBackendError(gl_error_message(e)) from e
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
    check_egl_device()


_EGL_CHECKED: set[str] = set()


def check_egl_device() -> None:
    """Raise GLBackendError when the chosen EGL device (``MUJOCO_EGL_DEVICE_ID``) is not there or cannot
    initialise a display: before the renderer is made, for the same reason as ``check_display``."""
    chosen = os.environ.get("MUJOCO_EGL_DEVICE_ID", "")
    if os.environ.get("MUJOCO_GL", "").lower() != "egl" or not chosen or chosen in _EGL_CHECKED:
        return
    try:
        from mujoco.egl import egl_ext

        devices = egl_ext.eglQueryDevicesEXT()
    except Exception as e:  # no EGL library: mujoco's own renderer reports it
        raise GLBackendError(gl_error_message(e)) from e
    index = int(chosen)
    if not 0 <= index < len(devices):
        raise GLBackendError(
            gl_error_message(
                RuntimeError(
                    f"EGL device {index} does not exist: this process sees {len(devices)} EGL device(s)"
                )
            )
        )
    display = egl_ext.eglGetPlatformDisplayEXT(egl_ext.EGL_PLATFORM_DEVICE_EXT, devices[index], None)
    try:
        ok = (
            display != egl_ext.EGL_NO_DISPLAY
            and egl_ext.eglInitialize(display, None, None) == egl_ext.EGL_TRUE
        )
    except Exception:  # PyOpenGL raises GLError or returns EGL_FALSE, depending on its configuration
        ok = False
    if not ok:
        raise GLBackendError(
            gl_error_message(RuntimeError(f"EGL device {index} cannot initialise a display"))
        )
    _EGL_CHECKED.add(chosen)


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


def egl_device_note() -> str:
    """What the message says about the EGL device when one was chosen ('' otherwise)."""
    if os.environ.get("MUJOCO_GL", "").lower() != "egl" or not os.environ.get("MUJOCO_EGL_DEVICE_ID"):
        return ""
    source = os.environ.get(SOURCE_VAR, "MUJOCO_EGL_DEVICE_ID (set by the user)")
    return (
        f"The EGL device was MUJOCO_EGL_DEVICE_ID={os.environ['MUJOCO_EGL_DEVICE_ID']}, from {source}. If that "
        "device cannot make a context: check the job sees the GPU (nvidia-smi), that the NVIDIA EGL vendor file "
        "is found (__EGL_VENDOR_LIBRARY_FILENAMES=/usr/share/glvnd/egl_vendor.d/10_nvidia.json), or set "
        "MUJOCO_EGL_DEVICE_ID to an index below the number of EGL devices (`python -m afa.doctor` lists them).\n"
    )


def gl_error_message(cause: BaseException) -> str:
    backend = os.environ.get("MUJOCO_GL", "<unset>")
    return (
        f"MuJoCo could not create an OpenGL context with MUJOCO_GL={backend} ({type(cause).__name__}: {cause}).\n"
        + egl_device_note()
        + "Headless rendering needs one of:\n"
        "  MUJOCO_GL=egl     with EGL installed (Debian/Ubuntu: apt-get install libegl1; Mesa's llvmpipe "
        "works without a GPU)\n"
        "  MUJOCO_GL=osmesa  with OSMesa installed (Debian/Ubuntu: apt-get install libosmesa6)\n"
        "  MUJOCO_GL=glfw    only with a display (X11/Wayland).\n"
        "Set MUJOCO_GL before Python starts, e.g. `MUJOCO_GL=osmesa snakemake ...` (afa defaults it to egl "
        "when unset, but only if afa.sim.metaworld is imported before mujoco itself)."
    )
