"""What every artifact module shares: atomic writes, HDF5 attribute decoding, errors that name the file.

Every output of the pipeline is written to a temporary name in the destination folder and renamed
only when complete, so a crash or a kill never leaves a file that a rerun would trust. A temporary left
behind by a killed writer (``.<stem>.XXXXXXXX.tmp<suffix>``) is removed by the next write of the same
output, and only that output's temporaries are touched.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "ArtifactError",
    "atomic_path",
    "stale_temporaries",
    "require_file",
    "plain_value",
    "plain_attrs",
    "parse_bool",
    "display_label",
    "open_h5",
    "rebuild_hint",
]

RANDOM_INIT_TAG = "(random init)"


class ArtifactError(ValueError):
    """A pipeline file is missing, truncated or not what its name says; the message says how to rebuild it."""


def _tmp_pattern(path: Path, suffix: str) -> re.Pattern[str]:
    # tempfile.mkstemp's random part: 8 characters of [a-z0-9_]
    return re.compile(rf"^\.{re.escape(path.stem)}\.[a-z0-9_]{{8}}\.tmp{re.escape(suffix)}$")


def stale_temporaries(path: str | os.PathLike, suffix: str | None = None) -> list[Path]:
    """Temporaries of ``path`` left by an interrupted :func:`atomic_path` (same folder, same stem)."""
    path = Path(path)
    suffix = path.suffix if suffix is None else suffix
    if not path.parent.is_dir():
        return []
    pat = _tmp_pattern(path, suffix)
    return sorted(p for p in path.parent.iterdir() if pat.match(p.name))


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` only if the block succeeds.

    Args:
        path: final destination.
        suffix: suffix of the temporary file (defaults to the destination's, so that libraries which
            pick a format from the extension, e.g. matplotlib, still work).

    Temporaries of the same destination left by a killed earlier write are removed first. The temporary
    lives in the same folder, so the final ``os.replace`` is atomic on POSIX. On any exception the
    temporary file is removed and the destination is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix if suffix is None else suffix
    for stale in stale_temporaries(path, suffix):
        stale.unlink(missing_ok=True)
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


def plain_value(v: Any) -> Any:
    """An HDF5 attribute as a plain Python value: bytes -> str, numpy arrays/scalars -> lists/scalars."""
    if isinstance(v, bytes):
        return v.decode()
    if hasattr(v, "tolist"):  # numpy arrays and numpy scalars
        return v.tolist()
    return v


def plain_attrs(attrs: Mapping[str, Any]) -> dict[str, Any]:
    """Every attribute of an HDF5 object as plain Python values (see :func:`plain_value`)."""
    return {k: plain_value(v) for k, v in attrs.items()}


def parse_bool(v: Any) -> bool:
    """A boolean as written by any of our tables or attributes: True/False, 1/0, "1", "true", "1.0"."""
    if isinstance(v, str):
        s = v.strip().lower()
        if s in ("1", "true", "1.0", "yes"):
            return True
        if s in ("0", "false", "0.0", "no", ""):
            return False
        raise ValueError(f"not a boolean: {v!r}")
    return bool(v)


def display_label(label: str, random_init: bool) -> str:
    """A PVR's label as every table and figure shows it: random-weight controls carry "(random init)" once."""
    label = str(label)
    if random_init and "random init" not in label.lower():
        return f"{label} {RANDOM_INIT_TAG}"
    return label


def require_file(path: str | os.PathLike, made_by: str) -> Path:
    """Raise a FileNotFoundError that names the rule/command that makes ``path``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing; it is made by {made_by}")
    return path


def rebuild_hint(path: str | os.PathLike, rule: str) -> str:
    """How to rebuild one file: its rule and the exact command."""
    return f"it is made by rule `{rule}`; rebuild it with `snakemake --cores 2 --force {path}`"


@contextlib.contextmanager
def open_h5(path: str | os.PathLike, what: str, rule: str, mode: str = "r") -> Iterator[Any]:
    """Open an HDF5 artifact for reading; a missing, truncated or corrupted file raises :class:`ArtifactError`
    naming the file, what is wrong and how to rebuild it (instead of h5py's bare ``OSError``)."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} ({what}) is missing; {rebuild_hint(path, rule)}")
    try:
        f = h5py.File(path, mode)
    except OSError as exc:
        raise ArtifactError(
            f"{path} ({what}) cannot be opened as HDF5 ({exc}); it is truncated or corrupted: "
            f"{rebuild_hint(path, rule)}"
        ) from None
    try:
        yield f
    except (OSError, KeyError) as exc:
        if isinstance(exc, KeyError) and not str(exc).startswith("\"Unable to"):
            raise
        raise ArtifactError(
            f"{path} ({what}) is damaged: reading it failed ({exc}); {rebuild_hint(path, rule)}"
        ) from None
    finally:
        f.close()
