"""The fingerprint of a results tree: the machine, the numeric mode and the library versions that made it.

Two trees with the same config and seeds are byte-identical only where their fingerprints agree on what
decides the bits (``golden_key``): the architecture, the numeric mode (``afa.core.numerics``) and the versions
of torch, MKL, oneDNN, numpy, MuJoCo, Mesa and HDF5. The CPU model is recorded, not compared: under the
pinned mode it should not matter (``docs/reproducibility.md``). The workflow's rule ``fingerprint`` writes
``results/fingerprint.json`` (the run's manifest) and ``reports/fingerprint.md`` (the lines at the top of a
snapshot's README).
"""

from __future__ import annotations

import json
import os
import platform
import re
import sys
from collections.abc import Mapping
from importlib import metadata
from typing import Any

from afa.core.numerics import PINNED, cpu_flags, cpu_model, numeric_env

__all__ = [
    "ISA_FLAGS",
    "THREAD_VARS",
    "fingerprint",
    "fingerprint_markdown",
    "golden_key",
    "machine_key",
    "write_fingerprint",
]

# The CPU flags that decide which kernels the libraries may pick (the full list is long and says nothing more).
ISA_FLAGS = (
    "sse4_2", "avx", "avx2", "fma", "f16c", "avx512f", "avx512dq", "avx512bw", "avx512vl", "avx512_vnni",
    "avx512_bf16", "avx512_fp16", "amx_tile", "amx_bf16", "avx_vnni", "asimd", "sve", "sve2",
)  # fmt: skip
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "LP_NUM_THREADS")
# What must agree for two trees to be byte-identical (the CPU model and thread counts are outside it).
GOLDEN_KEYS = ("machine", "pinned", "torch", "mkl", "onednn", "numpy", "mujoco", "mesa", "hdf5")


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def machine_key(mode: str, environ: Mapping[str, str] | None = None) -> dict[str, Any]:
    """What identifies this machine and environment without importing any numeric library (cheap enough for
    the workflow's parse): a rule's params, so the fingerprint is written again where any of it changes."""
    nm = numeric_env(mode, environ=os.environ if environ is None else environ)
    flags = cpu_flags()
    return {
        "machine": platform.machine(),
        "cpu": cpu_model(),
        "isa": [f for f in ISA_FLAGS if f in flags],
        "numerics": nm.summary(),
        "packages": {d: _version(d) for d in ("torch", "numpy", "mujoco", "h5py", "metaworld")},
    }


def _torch_facts() -> dict[str, Any]:
    import torch

    config = torch.__config__.show()
    mkl = re.search(r"Math Kernel Library Version ([\w.\-]+)", config)
    onednn = re.search(r"MKL-DNN v([\w.]+)", config)
    return {
        "torch": torch.__version__,
        "aten_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "mkl": mkl.group(1) if mkl else None,
        "onednn": onednn.group(1) if onednn else None,
        "torch_threads": torch.get_num_threads(),
        "torch_interop_threads": torch.get_num_interop_threads(),
        "cuda": torch.version.cuda if torch.cuda.is_available() else None,
    }


def _numpy_facts() -> dict[str, Any]:
    import numpy as np

    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as mu  # type: ignore[no-redef]
    found = [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]
    return {
        "numpy": np.__version__,
        "numpy_simd_baseline": list(mu.__cpu_baseline__),
        "numpy_simd_used": found,
    }


def _gl_facts() -> dict[str, Any]:
    """Mesa's version and llvmpipe's vector width, from the GL strings of an offscreen MuJoCo context."""
    try:
        import mujoco
        from OpenGL import GL

        ctx = mujoco.GLContext(16, 16)
        ctx.make_current()
        try:
            version = GL.glGetString(GL.GL_VERSION).decode()
            renderer = GL.glGetString(GL.GL_RENDERER).decode()
        finally:
            ctx.free()
    except Exception as err:  # no GL here: recorded, not fatal
        return {"gl_version": None, "gl_renderer": None, "gl_error": f"{type(err).__name__}: {err}"}
    mesa = re.search(r"Mesa ([\w.\-]+)", version)
    return {"gl_version": version, "gl_renderer": renderer, "mesa": mesa.group(1) if mesa else None}


def fingerprint(mode: str | None = None, environ: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The fingerprint of the running process: machine, numeric mode, libraries, threads.

    Args:
        mode: the configured ``numerics.mode`` (None: not known to the caller).
        environ: the environment the jobs inherit (``os.environ``).
    """
    environ = os.environ if environ is None else environ
    flags = cpu_flags()
    fp: dict[str, Any] = {
        "machine": platform.machine(),
        "cpu": cpu_model(),
        "isa": [f for f in ISA_FLAGS if f in flags],
        "cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "os": platform.platform(),
        "python": sys.version.split()[0],
        "mode": mode,
        "pinned": bool(mode) and numeric_env(mode, environ=environ).pinned,
        "env": {k: environ.get(k) for k in (*PINNED, *THREAD_VARS, "MUJOCO_GL")},
    }
    fp.update(_torch_facts())
    fp.update(_numpy_facts())
    import mujoco

    fp["mujoco"] = mujoco.__version__
    try:
        import h5py

        fp["hdf5"], fp["h5py"] = h5py.version.hdf5_version, h5py.__version__
    except ImportError:
        fp["hdf5"] = fp["h5py"] = None
    fp.update(_gl_facts())
    return fp


def golden_key(fp: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a fingerprint that must agree for byte-identical results."""
    return {k: fp.get(k) for k in GOLDEN_KEYS}


def fingerprint_markdown(fp: Mapping[str, Any]) -> str:
    """The fingerprint as the few lines at the top of a snapshot's README."""
    pins = " ".join(f"`{k}={fp['env'][k]}`" for k in PINNED if fp["env"].get(k))
    mode = f"`numerics.mode: {fp['mode']}`" + (f", pinned: {pins}" if fp["pinned"] else ", not pinned")
    threads = ", ".join(f"{k}={v}" for k, v in fp["env"].items() if k in THREAD_VARS and v) or "unset"
    lines = [
        f"- Machine: {fp['cpu']} ({fp['machine']}, {fp['cpus']} CPUs; ISA {' '.join(fp['isa']) or 'unknown'}); "
        f"{fp['os']}, Python {fp['python']}",
        f"- Numeric mode: {mode}; ATen's kernels: {fp['aten_cpu_capability']}",
        f"- Libraries: torch {fp['torch']} (MKL {fp['mkl']}, oneDNN {fp['onednn']}), numpy {fp['numpy']} "
        f"(SIMD used: {' '.join(fp['numpy_simd_used']) or 'baseline only'}), MuJoCo {fp['mujoco']}, "
        f"HDF5 {fp['hdf5']}, GL: {fp['gl_renderer'] or 'none'} / {fp['gl_version'] or fp.get('gl_error')}",
        f"- Threads: each job sets its rule's threads; the fingerprint job saw torch {fp['torch_threads']} "
        f"intra-op / {fp['torch_interop_threads']} inter-op, {threads}",
    ]
    return "\n".join(lines) + "\n"


def write_fingerprint(json_path: str | os.PathLike, md_path: str | os.PathLike, mode: str) -> dict[str, Any]:
    """Write the fingerprint of this process to ``json_path`` and ``md_path`` (temporary name, then rename)."""
    fp = fingerprint(mode)
    for path, text in ((json_path, json.dumps(fp, indent=2) + "\n"), (md_path, fingerprint_markdown(fp))):
        tmp = f"{path}.part"
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return fp
