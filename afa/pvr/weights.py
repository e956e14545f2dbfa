"""Weight files of the PVR zoo: where they are, download, and the checked load.

Every PVR with pretrained weights has one entry in ``resources/weights/manifest.yaml`` (file name,
URL or hub id, the keys its key map may drop). The pieces live by concept:
- ``afa.pvr.checkpoint``: reading a file without running code (safetensors / ``weights_only``);
- ``afa.pvr.lock``: checksums, the weights lock ``weights.lock.yaml`` (sha256, size, revision);
- ``afa.pvr.keymaps``: publisher key layouts -> our state_dict, the drop check, the strict load.

``load_checkpoint`` is the one load path: resolve the file, check its sha256 against the manifest (PyPI
weights) or the lock (recording it on the first load), then read it safely.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import shutil
import tempfile
import urllib.request
from collections.abc import Mapping
from pathlib import Path
from typing import Any

# The manifest's one parser is torch-free (the workflow reads it at start-up): afa.io.manifest.
from afa.io.manifest import MANIFEST, WeightEntry, load_manifest, manifest_entry
from afa.pvr.checkpoint import HARMLESS_GLOBALS, UnsafeCheckpointError, read_state_dict
from afa.pvr.keymaps import KeyMapError, check_drops, load_into
from afa.pvr.lock import (
    ChecksumError,
    check_lock,
    hf_revision,
    lock_path,
    name_sha256_prefix,
    pinned_url,
    read_lock,
    record_lock,
    sha256_file,
    verify_file,
)

log = logging.getLogger(__name__)

__all__ = [
    "MANIFEST", "WeightEntry", "ChecksumError", "KeyMapError", "MissingWeightsError", "UnsafeCheckpointError",
    "HARMLESS_GLOBALS", "name_sha256_prefix", "load_manifest", "manifest_entry", "resolve_weights",
    "sha256_file", "verify_file", "read_state_dict", "fetch_weights", "load_checkpoint", "lock_state",
    "verify_locked", "lock_path", "read_lock", "check_drops", "load_into",
]


class MissingWeightsError(FileNotFoundError):
    """A weight file that is not on disk; the message says where it comes from and where it goes."""


def resolve_weights(entry: WeightEntry, weights_dir: str | os.PathLike) -> Path:
    """Path of an entry's weight file; raises MissingWeightsError naming source and destination."""
    if entry.package:
        spec = importlib.util.find_spec(entry.package)
        if spec is None or not spec.submodule_search_locations:
            raise MissingWeightsError(
                f"weights of {entry.name!r} ({entry.file}) come from the {entry.origin()}, which is not installed"
            )
        path = Path(next(iter(spec.submodule_search_locations))) / entry.file
        if not path.is_file():
            raise MissingWeightsError(f"{path} is missing from the installed package {entry.package!r}")
        return path
    path = Path(weights_dir) / entry.file
    if not path.is_file():
        raise MissingWeightsError(
            f"weight file {entry.file!r} of PVR {entry.name!r} is missing: expected at {path}. "
            f"It comes from {entry.origin()}"
            + (f" ({entry.source})" if entry.source else "")
            + f". Download it there (with internet: `snakemake --cores 1 weights`, or "
            f"`python -m afa.pvr fetch {entry.name}`), or place the file at {path} by hand."
        )
    return path


def _lock_of(manifest: str | os.PathLike | None) -> Path:
    return lock_path(manifest or MANIFEST)


def _verified(entry: WeightEntry, path: Path, manifest: str | os.PathLike | None, revision: str | None = None) -> str:
    """sha256 of ``path``, checked against the manifest's (PyPI weights) or the lock (recorded if new)."""
    sha = verify_file(path, entry.sha256, names=(entry.file,), package=entry.package)
    if entry.sha256 is None:
        check_lock(_lock_of(manifest), entry.name, path, sha, revision)
    return sha


def load_checkpoint(name: str, weights_dir: str | os.PathLike = "resources/weights",
                    manifest: str | os.PathLike | None = None) -> tuple[Mapping[str, Any], str, WeightEntry]:
    """(checkpoint, sha256, manifest entry) of a PVR: resolved, verified (manifest or lock), read safely."""
    entry = manifest_entry(name, manifest)
    path = resolve_weights(entry, weights_dir)  # raises before any work
    sha = _verified(entry, path, manifest, hf_revision(entry.url))
    return read_state_dict(path), sha, entry


def lock_state(name: str, weights_dir: str | os.PathLike = "resources/weights",
               manifest: str | os.PathLike | None = None) -> str:
    """"locked" (lock entry or manifest sha256), "unlocked" (file present, not in the lock) or "absent"."""
    entry = manifest_entry(name, manifest)
    try:
        resolve_weights(entry, weights_dir)
    except MissingWeightsError:
        return "absent"
    return "locked" if entry.sha256 or name in read_lock(_lock_of(manifest)) else "unlocked"


def verify_locked(name: str, weights_dir: str | os.PathLike = "resources/weights",
                  manifest: str | os.PathLike | None = None, sha256: bool = True) -> str:
    """Preflight: ``lock_state``'s answer, with a present file checked against its pin; records nothing.

    The pin is the manifest's sha256 (PyPI weights) or the lock entry (sha256 and size). A mismatch
    raises ChecksumError naming the file, both values and the fix. ``sha256=False`` compares sizes
    only, with the lock (no read of the file; a manifest sha256 is then not checked).
    """
    state = lock_state(name, weights_dir, manifest)
    if state != "locked":
        return state
    entry = manifest_entry(name, manifest)
    path = resolve_weights(entry, weights_dir)
    locked = read_lock(_lock_of(manifest)).get(name)
    if locked is not None and int(locked.get("size", -1)) != path.stat().st_size:
        raise ChecksumError(
            f"{path} is not the file locked for {name!r} in {_lock_of(manifest)}: {locked.get('size')} bytes "
            f"locked, {path.stat().st_size} found. If the file is damaged or was swapped, delete it and download "
            f"it again (`python -m afa.pvr fetch {name}`); if you replaced it on purpose, delete the {name!r} "
            "entry from the lock and load it again."
        )
    if sha256:
        sha = verify_file(path, entry.sha256, names=(entry.file,), package=entry.package)
        if entry.sha256 is None:
            check_lock(_lock_of(manifest), name, path, sha)  # known to the lock: verifies, never records
    return state


def _download(url: str, tmp: str, entry: WeightEntry, dest: Path) -> str | None:
    """Copy ``url`` into ``tmp``; returns the Hugging Face commit the hub served (X-Repo-Commit), if any."""
    log.info("downloading %s -> %s", url, dest)
    req = urllib.request.Request(url, headers={"User-Agent": "afa-weights"})
    try:
        with urllib.request.urlopen(req, timeout=60) as r, open(tmp, "wb") as f:
            shutil.copyfileobj(r, f, length=1 << 20)
            return r.headers.get("X-Repo-Commit")
    except OSError as e:  # URLError, timeouts, refused connections: offline machines end here
        raise MissingWeightsError(
            f"could not download the weights of {entry.name!r} from {url} ({e}); with no internet, "
            f"get {entry.file!r} elsewhere ({entry.source or entry.origin()}) and place it at {dest}"
        ) from e


def fetch_weights(
    name: str, weights_dir: str | os.PathLike = "resources/weights", manifest: str | os.PathLike | None = None
) -> Path:
    """Download one PVR's weight file (needs internet), verify it, lock it, and move it into place.

    The download goes to a temporary name in ``weights_dir`` and is renamed only once its sha256
    matches the manifest or the lock (where neither knows it: once it loads as a checkpoint, and then
    its sha256, size and revision are recorded in the lock). A Hugging Face URL is fetched at the
    commit the lock records, when it records one. A file already present is verified and kept.
    """
    entry = manifest_entry(name, manifest)
    if entry.package:
        return resolve_weights(entry, weights_dir)
    dest = Path(weights_dir) / entry.file
    locked = read_lock(_lock_of(manifest)).get(name) or {}
    if dest.is_file():
        _verified(entry, dest, manifest, locked.get("revision") or hf_revision(entry.url))
        return dest
    if not entry.url:
        raise MissingWeightsError(
            f"no download URL is known for {entry.name!r}; get {entry.file!r} from {entry.source} "
            f"and place it at {dest}"
        )
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=f".part{dest.suffix}", dir=dest.parent)
    os.close(fd)
    try:
        url = pinned_url(entry.url, locked.get("revision"))
        served = _download(url, tmp, entry, dest)
        found = verify_file(tmp, entry.sha256, names=(entry.file, entry.url))
        if entry.sha256 is None:
            if locked:
                check_lock(_lock_of(manifest), name, tmp, found)  # raises on a mismatch
            else:
                read_state_dict(tmp)  # nothing to compare with: it must at least load as a checkpoint
        os.replace(tmp, dest)
        if entry.sha256 is None and not locked:
            record_lock(_lock_of(manifest), name, {"file": dest.name, "sha256": found, "size": dest.stat().st_size,
                                                   "revision": served or hf_revision(url)})
        log.info("%s: sha256 %s", dest, found)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return dest
