"""The policy checkpoint ``results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt`` (rule ``train``).

A torch zip file holding ``{"state_dict": {name: tensor}, "config": {plain values}}``, readable with
``torch.load(weights_only=True)``: no pickled objects. ``config`` holds the architecture (``pooling``,
``pooling_kwargs``, ``in_features``, ``grid``, widths, proprio statistics), what it was trained on (``pvr``,
``task``, ``seed``, ``features_attrs``: the feature cache's attributes) and the training config.

The bytes depend only on the contents: the archive is written through an in-memory buffer (torch names
the zip's root folder after the file otherwise, and the file is a random temporary name), so two identical
trainings give byte-identical files and a checksum of ``results/`` is a reproducibility check.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

from afa.io.common import ArtifactError, atomic_path, rebuild_hint

__all__ = ["RULE", "FORMAT", "write_checkpoint", "read_checkpoint"]

RULE = "train"
FORMAT = 1


def write_checkpoint(path: str | os.PathLike, state_dict: dict[str, Any], config: dict[str, Any]) -> None:
    """Write ``{"state_dict", "config"}`` atomically, with bytes that depend only on the contents."""
    import torch

    buf = io.BytesIO()
    torch.save({"state_dict": state_dict, "config": config}, buf)
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(buf.getvalue())


def read_checkpoint(path: str | os.PathLike, map_location: Any = "cpu") -> tuple[dict[str, Any], dict[str, Any]]:
    """(state_dict, config) of a policy checkpoint; a missing, truncated or foreign file raises naming it."""
    import pickle

    import torch

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} (policy checkpoint) is missing; {rebuild_hint(path, RULE)}")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as exc:
        first = str(exc).split("\n")[0].split(". ")[0]
        raise ArtifactError(
            f"{path} holds pickled Python objects, which a policy checkpoint never does ({first}); it was not "
            f"loaded. It is not a file of this pipeline: {rebuild_hint(path, RULE)}"
        ) from None
    except (RuntimeError, OSError, EOFError, ValueError) as exc:
        raise ArtifactError(
            f"{path} (policy checkpoint) cannot be read ({type(exc).__name__}: {str(exc).splitlines()[0]}); it is "
            f"truncated or corrupted: {rebuild_hint(path, RULE)}"
        ) from None
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt or "config" not in ckpt:
        raise ArtifactError(f"{path} is not a policy checkpoint (expected keys 'state_dict' and 'config'); "
                            f"{rebuild_hint(path, RULE)}")  # fmt: skip
    return ckpt["state_dict"], ckpt["config"]
