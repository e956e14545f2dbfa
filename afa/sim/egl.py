"""Which EGL device a job renders on: the GPU its allocation gave it, not the node's first.

MuJoCo's EGL backend picks ``MUJOCO_EGL_DEVICE_ID`` among *all* EGL devices the process can see, and
``CUDA_VISIBLE_DEVICES`` does not restrict that list. On a multi-GPU node every job would render on
physical GPU 0 whatever SLURM allocated (or fail where GPUs are in exclusive-process mode). Two cases:

* **unconstrained** (every ``/dev/nvidiaN`` can be opened): the EGL list holds every GPU of the node in
  the driver's order, so the job's device is its *physical* index: SLURM's ``SLURM_STEP_GPUS`` /
  ``SLURM_JOB_GPUS`` (physical indices) or, outside SLURM, the first ``CUDA_VISIBLE_DEVICES`` entry (an
  index or a ``GPU-``/``MIG-`` UUID, looked up in ``nvidia-smi``'s table);
* **constrained** (SLURM's cgroup ``ConstrainDevices=yes``: only the allocated ``/dev/nvidiaN`` open):
  the EGL list holds only the allocated GPUs, so the job's device is ``0``.

:func:`egl_device_id` is the rule (a pure function of the environment and two facts about the node);
:func:`ensure_egl_device` applies it before mujoco is imported (``afa.sim.gl.ensure_gl_backend``).
"""

from __future__ import annotations

import glob
import os
import re
import subprocess
from collections.abc import Callable, Mapping

__all__ = ["egl_device_id", "ensure_egl_device", "devices_constrained", "gpu_uuids", "EGLDeviceError"]

# Set by ensure_egl_device: where MUJOCO_EGL_DEVICE_ID came from (for error messages and the preflight).
SOURCE_VAR = "AFA_EGL_DEVICE_SOURCE"


class EGLDeviceError(ValueError):
    """The job's GPU allocation does not name an EGL device (bad variable or unknown UUID)."""


def _entries(value: str | None) -> list[str]:
    """The devices a CUDA_VISIBLE_DEVICES-like list names; empty for unset, '', 'NoDevFiles', '-1'."""
    if value is None:
        return []
    items = [v.strip() for v in value.split(",") if v.strip()]
    if not items or items[0] in ("NoDevFiles", "-1") or items[0].startswith("-"):
        return []  # CUDA stops at the first invalid entry: '-1' hides every GPU
    return items


def _index(entry: str, uuids: Mapping[str, int], var: str) -> int:
    if entry.isdigit():
        return int(entry)
    for uuid, index in uuids.items():
        if uuid == entry or uuid.startswith(entry):  # CUDA accepts a unique UUID prefix
            return index
    if re.match(r"^(GPU|MIG)-", entry):
        known = ", ".join(sorted(uuids)) or "none: nvidia-smi listed no GPU"
        raise EGLDeviceError(
            f"{var}={entry!r} is not the UUID of a GPU of this node (known: {known}). Fix: allocate the GPU "
            "through SLURM, or set MUJOCO_EGL_DEVICE_ID to its EGL index yourself."
        )
    raise EGLDeviceError(
        f"{var}={entry!r} is neither a GPU index nor a GPU-/MIG- UUID. Fix: correct {var}, or set "
        "MUJOCO_EGL_DEVICE_ID yourself."
    )


def egl_device_id(
    env: Mapping[str, str], *, constrained: bool, uuids: Mapping[str, int] | None = None
) -> tuple[int | None, str]:
    """(EGL device index for this job or None for "no GPU: leave MuJoCo's default", where it came from).

    ``env`` is the job's environment, ``constrained`` whether only the allocated GPUs' device files can
    be opened (cgroup-constrained), ``uuids`` the node's GPU UUID -> physical index table (nvidia-smi).
    An explicit ``MUJOCO_EGL_DEVICE_ID`` always wins.
    """
    if env.get("MUJOCO_EGL_DEVICE_ID", "") != "":
        return int(env["MUJOCO_EGL_DEVICE_ID"]), "MUJOCO_EGL_DEVICE_ID (set by the user)"
    for var in ("SLURM_STEP_GPUS", "SLURM_JOB_GPUS", "CUDA_VISIBLE_DEVICES"):
        entries = _entries(env.get(var))
        if not entries:
            continue
        if constrained:
            return 0, f"{var}={env[var]} (cgroup-constrained: only the allocated GPUs are EGL devices)"
        return _index(entries[0], uuids or {}, var), f"{var}={env[var]} (physical index)"
    if "CUDA_VISIBLE_DEVICES" in env:
        return None, f"CUDA_VISIBLE_DEVICES={env['CUDA_VISIBLE_DEVICES']!r}: no GPU"
    return None, "no GPU allocated (no SLURM_*_GPUS, no CUDA_VISIBLE_DEVICES)"


def _can_open(path: str) -> bool | None:
    """True / False (permission denied: the cgroup hides it) / None (gone or not a device)."""
    try:
        os.close(os.open(path, os.O_RDONLY))
    except PermissionError:
        return False
    except OSError:
        return None
    return True


def devices_constrained(
    pattern: str = "/dev/nvidia[0-9]*", can_open: Callable[[str], bool | None] = _can_open
) -> bool:
    """True when some GPU device file exists but cannot be opened (SLURM's cgroup device constraint)."""
    nodes = [p for p in sorted(glob.glob(pattern)) if re.search(r"nvidia\d+$", p)]
    return any(can_open(p) is False for p in nodes)


def gpu_uuids() -> dict[str, int]:
    """The node's GPU (and MIG) UUID -> physical index table from ``nvidia-smi -L``; {} without it."""
    try:
        out = subprocess.run(["nvidia-smi", "-L"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return {}
    table: dict[str, int] = {}
    index = -1
    for line in out.splitlines():
        m = re.match(r"\s*GPU (\d+):.*\(UUID: (GPU-[0-9a-fA-F-]+)\)", line)
        if m:
            index = int(m.group(1))
            table[m.group(2)] = index
        m = re.search(r"\(UUID: (MIG-[0-9a-fA-F-]+)\)", line)
        if m and index >= 0:
            table[m.group(1)] = index
    return table


def ensure_egl_device(env: dict[str, str] | None = None) -> int | None:
    """Set ``MUJOCO_EGL_DEVICE_ID`` from the job's allocation when rendering with EGL; the index or None.

    Call before mujoco is imported. Does nothing for the other backends or where no GPU is allocated
    (Mesa's llvmpipe then renders on the CPU).
    """
    env = os.environ if env is None else env
    if env.get("MUJOCO_GL", "egl").lower() != "egl":
        return None
    if SOURCE_VAR in env:  # already mapped in this process or its parent (the variables are inherited)
        return int(env["MUJOCO_EGL_DEVICE_ID"]) if env.get("MUJOCO_EGL_DEVICE_ID") else None
    uuids = gpu_uuids() if re.search(r"(GPU|MIG)-", env.get("CUDA_VISIBLE_DEVICES", "")) else {}
    index, source = egl_device_id(env, constrained=devices_constrained(), uuids=uuids)
    env[SOURCE_VAR] = source
    if index is not None:
        env["MUJOCO_EGL_DEVICE_ID"] = str(index)
    return index
