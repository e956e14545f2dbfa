"""The numeric mode of every job: which CPU code paths torch, MKL, oneDNN, numpy and Mesa may pick.

Those libraries choose their kernels by the CPU they find (AVX-512, AVX2, or a plain path), and two kernels for
the same operation may round differently: a different last bit of a policy's weights, and near a success
boundary a different closed-loop success. The pinned mode ``avx2`` sets, in every job's environment before
torch, numpy or the renderer is loaded, the variables that make them use their AVX2 paths, a level every
x86-64 CPU of the last decade has (Intel Haswell, 2013; AMD Excavator, 2015, and every Zen). Then an AVX-512
machine computes what an AVX2 machine computes (``docs/reproducibility.md`` says what was measured, and where).
``auto`` leaves the environment as it is: each library's own choice, fastest on the machine, not comparable
bit for bit with another machine's.

The workflow applies the mode when it is parsed (``workflow/rules/common.smk``, from the config key
``numerics.mode``), so every job inherits it: local jobs are children of that Snakemake process, and a cluster
job's Snakemake parses the workflow again on its node. Torch-free: nothing here imports a numeric library.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Mapping, MutableMapping
from dataclasses import dataclass, field

__all__ = [
    "MODES",
    "PINNED",
    "REQUIRED_FLAGS",
    "NumericMode",
    "apply_numeric_mode",
    "cpu_flags",
    "cpu_model",
    "numeric_env",
]

MODES = ("avx2", "auto")

# The AVX2 paths of every library whose kernels a job runs. Set (not defaulted): a value inherited from the
# shell would otherwise decide the bits, which is what the mode exists to prevent.
PINNED: dict[str, str] = {
    # ATen's vectorised CPU kernels (DispatchStub): default / avx2 / avx512. Measured to move the bits.
    "ATEN_CPU_CAPABILITY": "avx2",
    # MKL's code path (Conditional Numerical Reproducibility); STRICT also makes its BLAS results independent
    # of the thread count and of the arrays' alignment. MKL_CBWR=COMPATIBLE measured to move the bits.
    "MKL_CBWR": "AVX2,STRICT",
    # oneDNN's instruction set (convolutions of the CNN PVRs): capped at AVX2 (the legacy name beside it).
    "ONEDNN_MAX_CPU_ISA": "AVX2",
    "DNNL_MAX_CPU_ISA": "AVX2",
    # numpy's runtime-dispatched kernels (math functions, sorting): its AVX-512 variants switched off; an
    # unknown or absent feature is ignored by numpy.
    "NPY_DISABLE_CPU_FEATURES": (
        "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
    ),
    # numpy's and scipy's OpenBLAS: the Haswell (AVX2) kernels.
    "OPENBLAS_CORETYPE": "Haswell",
    # Mesa's llvmpipe (the CPU renderer): AVX-512 off in the code it compiles, 256-bit vectors (it takes
    # 512 where the CPU has AVX-512).
    "GALLIUM_OVERRIDE_CPU_CAPS": "avx",
    "LP_NATIVE_VECTOR_WIDTH": "256",
}

# What the pinned paths execute: without these flags (a CPU older than the level) the mode cannot apply.
REQUIRED_FLAGS = ("avx", "avx2", "fma", "f16c")
X86_64 = ("x86_64", "amd64")


def _cpuinfo(path: str = "/proc/cpuinfo") -> str:
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return ""


def _first_field(text: str, names: tuple[str, ...]) -> str | None:
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip() in names:
            return value.strip()
    return None


def cpu_model(cpuinfo: str | None = None) -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what ``platform`` says."""
    text = _cpuinfo() if cpuinfo is None else cpuinfo
    return _first_field(text, ("model name", "Model", "cpu model")) or platform.processor() or "unknown"


def cpu_flags(cpuinfo: str | None = None) -> frozenset[str]:
    """The CPU's feature flags (``flags`` on x86, ``Features`` on ARM), lower case; empty where unknown."""
    text = _cpuinfo() if cpuinfo is None else cpuinfo
    return frozenset((_first_field(text, ("flags", "Features")) or "").lower().split())


@dataclass(frozen=True)
class NumericMode:
    """The numeric mode a job runs under.

    Attributes:
        mode: the configured mode (``avx2`` or ``auto``).
        pinned: whether the pinned variables are set (``avx2`` on an x86-64 CPU with every required flag).
        env: the variables the mode sets (empty when not pinned).
        notes: why the mode does not apply on this machine, or which inherited values it replaced.
    """

    mode: str
    pinned: bool
    env: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def summary(self) -> str:
        """One line for a log: the mode and what it means here."""
        if self.pinned:
            return f"numerics.mode {self.mode}: pinned ({' '.join(f'{k}={v}' for k, v in self.env.items())})"
        why = "; ".join(self.notes) or "each library's automatic choice"
        return f"numerics.mode {self.mode}: not pinned ({why})"


def numeric_env(
    mode: str,
    *,
    machine: str | None = None,
    flags: frozenset[str] | None = None,
    environ: Mapping[str, str] | None = None,
) -> NumericMode:
    """The variables ``mode`` sets on this machine, without setting them.

    Args:
        mode: ``avx2`` (pinned) or ``auto``.
        machine: ``platform.machine()`` (given in tests).
        flags: the CPU's flags (given in tests).
        environ: the environment the job would inherit (``os.environ``).

    Returns:
        The mode, whether it pins, the variables and notes.

    Raises:
        ValueError: an unknown mode, naming the valid ones.
    """
    if mode not in MODES:
        raise ValueError(f"numerics.mode {mode!r} is not valid; valid values: {list(MODES)}")
    if mode == "auto":
        return NumericMode(mode, pinned=False, notes=("each library's automatic choice for this CPU",))
    machine = (machine or platform.machine()).lower()
    if machine not in X86_64:
        return NumericMode(
            mode, pinned=False, notes=(f"{machine} is not x86-64: AVX2 paths do not exist here",)
        )
    flags = cpu_flags() if flags is None else flags
    missing = [f for f in REQUIRED_FLAGS if f not in flags]
    if flags and missing:
        return NumericMode(
            mode, pinned=False, notes=(f"the CPU lacks {', '.join(missing)}: it cannot run the AVX2 paths",)
        )
    environ = os.environ if environ is None else environ
    replaced = tuple(
        f"{k}={environ[k]} in the environment replaced by {v}"
        for k, v in PINNED.items()
        if k in environ and environ[k] != v
    )
    return NumericMode(mode, pinned=True, env=dict(PINNED), notes=replaced)


def apply_numeric_mode(mode: str, environ: MutableMapping[str, str] | None = None) -> NumericMode:
    """Set ``mode``'s variables in ``environ`` (``os.environ``), which every job then inherits.

    Call it before any numeric library is imported in the processes that compute (the jobs are new processes,
    so the workflow's parse is early enough). ``auto`` changes nothing.
    """
    environ = os.environ if environ is None else environ
    result = numeric_env(mode, environ=environ)
    environ.update(result.env)
    return result
