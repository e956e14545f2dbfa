"""File helpers shared by every stage: atomic writes and HDF5 attribute conventions.

Every output of the pipeline is written to a temporary name in the destination folder and renamed
only when complete, so a crash or a kill never leaves a file that a rerun would trust.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["atomic_path", "write_json_attr", "read_json_attr", "require_file", "plain_value"]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` only if the block succeeds.

    Args:
        path: final destination.
        suffix: suffix of the temporary file (defaults to the destination's, so that libraries which
            pick a format from the extension, e.g. matplotlib, still work).

    The temporary file lives in the same folder, so the final ``os.replace`` is atomic on POSIX.
    On any exception the temporary file is removed and the destination is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    tmp_path.unlink()  # writers create the file themselves (h5py, torch.save, savefig)
    try:
        yield tmp_path
        if not tmp_path.exists():
            raise RuntimeError(f"atomic_path: nothing was written to the temporary file for {path}")
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_json_attr(attrs: Any, key: str, value: Any) -> None:
    """Store a JSON-serialisable value as a string attribute (readable by any HDF5 user)."""
    attrs[key] = json.dumps(value, sort_keys=True)


def read_json_attr(attrs: Any, key: str) -> Any:
    raw = attrs[key]
    if isinstance(raw, bytes):
        raw = raw.decode()
    return json.loads(raw)


def plain_value(v: Any) -> Any:
    """An HDF5 attribute as a plain Python value: bytes -> str, numpy arrays/scalars -> lists/scalars."""
    if isinstance(v, bytes):
        return v.decode()
    if hasattr(v, "tolist"):  # numpy arrays and numpy scalars
        return v.tolist()
    return v


def require_file(path: str | os.PathLike, made_by: str) -> Path:
    """Raise a FileNotFoundError that names the rule/command that makes ``path``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing; it is made by {made_by}")
    return path
