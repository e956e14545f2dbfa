"""The simulated worlds: MetaWorld (``afa.sim.metaworld``), the stages that record demonstrations in them
(``afa.sim.demos``) and draw their scenes (``afa.sim.scenes``), and the headless GL set-up they share
(``afa.sim.gl``)."""

from afa.sim.egl import SOURCE_VAR as EGL_SOURCE_VAR
from afa.sim.egl import egl_device_id, ensure_egl_device
from afa.sim.gl import GLBackendError, ensure_gl_backend, preload_torchvision

__all__ = ["EGL_SOURCE_VAR", "GLBackendError", "egl_device_id", "ensure_egl_device", "ensure_gl_backend",
           "preload_torchvision"]  # fmt: skip
