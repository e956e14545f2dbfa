"""Small foundations: logging set-up, thread control, device resolution, a stable hash.

Seeds come only from the ``{seed}`` wildcard: each consumer derives its own generator from it
(``stable_hash``-keyed torch generators for minibatches and actions, ``torch.manual_seed(seed)`` inside
``fork_rng`` for a policy's initial weights), so no global random state is ever relied on.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

__all__ = ["setup_logging", "set_threads", "stable_hash", "resolve_device"]


def set_threads(n: int) -> None:
    """Limit the job to the ``n`` cores Snakemake gave it: torch, BLAS and Mesa's llvmpipe renderer.

    Call before the first render: llvmpipe reads ``LP_NUM_THREADS`` when the GL context is created and
    otherwise starts one thread per machine core, which oversubscribes the CPU when jobs run side by side.
    """
    n = max(1, int(n))
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "LP_NUM_THREADS"):
        os.environ[var] = str(n)
    import torch

    torch.set_num_threads(n)
    # Subnormal floats run ~3x slower on x86 CPUs; TokenLearner's sigmoid maps produce them as training
    # goes on (measured: 0.31 -> 0.10 s a step at C=1280). Flushing them is deterministic.
    torch.set_flush_denormal(True)


def setup_logging(log_file: str | os.PathLike | None = None, level: int = logging.INFO) -> logging.Logger:
    """Log to ``log_file`` (the rule's log) and to stderr; returns the 'afa' logger."""
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_file:
        Path(log_file).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_file, mode="w"))
    logging.basicConfig(
        level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s", handlers=handlers, force=True
    )
    return logging.getLogger("afa")


def resolve_device(device: str) -> str:
    """``"auto"`` -> ``"cuda"`` when a GPU is visible, else ``"cpu"``; any other value is returned as is."""
    if device != "auto":
        return device
    import torch

    return "cuda" if torch.cuda.is_available() else "cpu"


def stable_hash(*parts: object) -> int:
    """A 31-bit hash of the parts' string forms that is the same in every process and Python version."""
    import zlib

    return zlib.crc32("\x1f".join(str(p) for p in parts).encode()) & 0x7FFFFFFF
