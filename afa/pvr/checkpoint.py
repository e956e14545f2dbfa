"""Reading a checkpoint without running code: safetensors, or ``torch.load(weights_only=True)``.

Some publishers' files hold plain Python objects besides tensors (an ``argparse.Namespace`` of training
arguments, as MAE-style trainers save it; numpy scalars in metric entries). ``torch.load(weights_only=True)``
refuses them; the loader then allows exactly the named harmless types of ``HARMLESS_GLOBALS`` (still
through torch's restricted unpickler, which never runs code) and refuses any other type by name.

torch matches an allowed object by the name the *file* uses. A numpy scalar pickled under numpy 1.x is
named ``numpy.core.multiarray.scalar``; under numpy 2 that object is ``numpy._core.multiarray.scalar``,
so each allowed object is passed together with the name it was asked for (``(obj, name)``).

Both of torch's formats are read the same way: the zip format (torch >= 1.6) and the older non-zip
("legacy") format, whose objects are found by loading and reading the type torch's refusal names.
"""

from __future__ import annotations

import importlib
import logging
import os
import pickle
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

log = logging.getLogger(__name__)

__all__ = ["HARMLESS_GLOBALS", "UnsafeCheckpointError", "read_state_dict"]


class UnsafeCheckpointError(RuntimeError):
    """A checkpoint holding pickled Python objects other than the harmless ones the loader allows."""


# Python types a checkpoint may hold besides tensors and containers: plain data, no code on unpickling.
# (argparse.Namespace: the `args` entry of MAE / DINO / iBOT / VC-1 training checkpoints; numpy scalars
# and dtypes: metric values such as a best accuracy; both numpy module names, numpy 1.x's and 2.x's.)
HARMLESS_GLOBALS = (
    "argparse.Namespace",
    "numpy.dtype",
    "numpy.core.multiarray.scalar",
    "numpy._core.multiarray.scalar",
    *(f"numpy.dtypes.{t}DType" for t in ("Bool", "Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32",
                                         "UInt64", "Float16", "Float32", "Float64", "LongLong", "ULongLong")),
)


def _allowed_global(name: str) -> Any:
    """The object ``name`` stands for, resolved under the numpy installed (numpy.core -> numpy._core)."""
    module, _, attr = name.rpartition(".")
    if module.startswith("numpy.core"):
        module = "numpy._core" + module[len("numpy.core") :]
    return getattr(importlib.import_module(module), attr)


def _maybe_global(name: str) -> Any:
    try:
        return _allowed_global(name)
    except (ImportError, AttributeError):
        return None


def _named_in(e: Exception) -> str:
    """The type torch's refusal names ("... but got <class 'X'>"), without the rest of its message."""
    m = re.search(r"got <class '([^']+)'>|Unsupported global: GLOBAL ([\w.]+)", str(e))
    return (m[1] or m[2]) if m else "unknown"


def _unsafe(path: Path, types: list[str]) -> UnsafeCheckpointError:
    return UnsafeCheckpointError(
        f"{path} holds pickled Python objects of types {types}, which this loader does not unpickle: a "
        f"pickle can run code, and only plain data types are allowed ({', '.join(HARMLESS_GLOBALS[:4])}, ...). "
        "If you trust the file, re-save its tensors alone (the state_dict) as .safetensors, point the "
        "manifest's `file` at it and record its sha256; if a type is plain data, add it to "
        "afa.pvr.checkpoint.HARMLESS_GLOBALS."
    )


def _unreadable(path: Path, e: Exception) -> RuntimeError:
    return RuntimeError(f"cannot read {path} as a checkpoint ({type(e).__name__}: {e}); delete it and "
                        "download it again")


def _safe_load(path: Path, names: list[str]) -> Any:
    """torch.load(weights_only=True) with exactly ``names`` allowed, each under the name the file uses."""
    allowed = [(_allowed_global(g), g) for g in names]
    if any(g.startswith("numpy.") for g in names):  # numpy 2 rebuilds a dtype through its dtype class
        allowed += [obj for g in HARMLESS_GLOBALS if g.startswith("numpy.dtypes.") and (obj := _maybe_global(g))]
    with torch.serialization.safe_globals(allowed):
        return torch.load(path, map_location="cpu", weights_only=True)


def _load_legacy(path: Path, first: Exception) -> Any:
    """A non-zip (torch < 1.6) file: allow each harmless type torch names, one load at a time."""
    names: list[str] = []
    e: Exception = first
    while len(names) <= len(HARMLESS_GLOBALS):
        g = _named_in(e)
        if g not in HARMLESS_GLOBALS or g in names:
            raise _unsafe(path, [g]) from None
        names.append(g)
        try:
            ckpt = _safe_load(path, names)
        except pickle.UnpicklingError as again:
            e = again
            continue
        log.info("%s (torch < 1.6 format): loaded with the harmless types %s allowed", path, names)
        return ckpt
    raise _unsafe(path, names)


def read_state_dict(path: str | os.PathLike) -> Mapping[str, Any]:
    """Load a checkpoint without unpickling code: safetensors, or torch.load(weights_only=True).

    A file that also holds plain Python objects is loaded when every such type is one of
    ``HARMLESS_GLOBALS`` (allowed by name for this one load); any other type raises
    ``UnsafeCheckpointError`` naming the types. Zip and pre-1.6 (non-zip) torch files alike.
    """
    path = Path(path)
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        return load_file(str(path), device="cpu")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        first = e  # a pickle with Python objects: see which ones below
    except Exception as e:  # truncated zip, not a checkpoint at all
        raise _unreadable(path, e) from e
    with open(path, "rb") as f:
        is_zip = torch.serialization._is_zipfile(f)
    if not is_zip:
        return _load_legacy(path, first)
    try:
        found = sorted(set(torch.serialization.get_unsafe_globals_in_checkpoint(path)))
    except Exception as e:
        raise _unreadable(path, e) from e
    refused = [g for g in found if g not in HARMLESS_GLOBALS]
    if refused or not found:
        raise _unsafe(path, refused or [_named_in(first)]) from None
    try:
        ckpt = _safe_load(path, found)
    except pickle.UnpicklingError as e:  # a type the scan did not list; name it, without torch's advice
        raise _unsafe(path, [_named_in(e)]) from None
    log.info("%s: loaded with the harmless types %s allowed", path, found)
    return ckpt
