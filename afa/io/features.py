"""The feature cache ``results/features/{pvr}/{task}.h5`` (rule ``features``; the analysis frames' cache
``results/analysis/features/{pvr}/{task}.h5`` has the same layout, rule ``frame_features``).

Frames in the order of the source file (demos or analysis frames). Datasets: ``global`` float32 (N, C);
``tokens`` float16 (N, L, C), one frame a chunk; ``attention`` float16 (N, heads, L) (ViTs only: the last
block's CLS-to-patch attention); ``episode``, ``step`` int32 (N,). Attributes: ``pvr``, ``label``,
``random_init``, ``embed_dim``, ``grid`` (h, w), ``num_prefix_tokens``, ``num_heads``, ``weights_sha256``
("" for random weights), ``preprocessing`` (JSON), ``source_sha`` (sha256 of the source file's attributes;
``demos_sha`` for the demos), ``task``, ``camera``, ``image_size`` (copied from the source), ``afa_version``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afa.io.common import ArtifactError, open_h5, plain_attrs, rebuild_hint
from afa.io.demos import demos_sha

__all__ = ["RULE", "FeatureSet", "FeatureHeader", "create_datasets", "write_attrs", "read_header",
           "load_features", "parse_grid"]

RULE = "features"
WHAT = "feature cache"
#: Attributes a policy checkpoint keeps of the cache it was trained on.
CHECKPOINT_ATTRS = ("pvr", "label", "random_init", "embed_dim", "grid", "num_prefix_tokens", "num_heads",
                    "weights_sha256", "preprocessing", "demos_sha", "task", "camera", "image_size")  # fmt: skip


def parse_grid(g: Any) -> tuple[int, int] | None:
    """The ``grid`` attribute as (h, w), or None where a PVR has no token grid."""
    if g is None:
        return None
    g = list(np.asarray(g).reshape(-1).tolist())
    return (int(g[0]), int(g[1])) if len(g) == 2 and min(g) > 0 else None


def _decode(attrs: dict[str, Any]) -> dict[str, Any]:
    a = dict(attrs)
    if isinstance(a.get("preprocessing"), str):
        a["preprocessing"] = json.loads(a["preprocessing"])
    a["grid"] = parse_grid(a.get("grid"))
    a["random_init"] = bool(a.get("random_init", False))
    a["weights_sha256"] = a.get("weights_sha256") or None
    for k in ("embed_dim", "num_prefix_tokens", "num_heads", "image_size"):
        if k in a and not isinstance(a[k], list):
            a[k] = int(a[k])
    return a


@dataclass
class FeatureHeader:
    """What a cache holds, without its arrays: decoded attrs, frame count, token count, what is present."""

    attrs: dict[str, Any]
    n_frames: int
    embed_dim: int
    num_tokens: int | None
    has_tokens: bool
    has_attention: bool

    @property
    def grid(self) -> tuple[int, int] | None:
        return self.attrs.get("grid")


@dataclass
class FeatureSet:
    """A feature cache in memory: ``global_feat`` float32 (N, C); ``tokens`` float16 (N, L, C) or None if not
    loaded; ``attention`` float16 (N, heads, L) or None; ``episode``, ``step`` int32 (N,); decoded ``attrs``."""

    global_feat: np.ndarray
    tokens: np.ndarray | None
    attention: np.ndarray | None
    episode: np.ndarray
    step: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)

    @property
    def pvr(self) -> str:
        return self.attrs["pvr"]

    @property
    def grid(self) -> tuple[int, int] | None:
        return self.attrs.get("grid")

    @property
    def random_init(self) -> bool:
        return bool(self.attrs["random_init"])

    def __len__(self) -> int:
        return len(self.global_feat)


def create_datasets(dst: Any, n: int, num_tokens: int, embed_dim: int, num_heads: int, has_attention: bool,
                    episode: np.ndarray, step: np.ndarray) -> tuple[Any, Any, Any]:
    """Empty ``global``/``tokens``/``attention`` datasets (returned) and the ``episode``/``step`` indices."""
    L, C = int(num_tokens), int(embed_dim)
    g = dst.create_dataset("global", (n, C), dtype="float32")
    t = dst.create_dataset("tokens", (n, L, C), dtype="float16", chunks=(1, L, C))
    a = dst.create_dataset("attention", (n, num_heads, L), dtype="float16", chunks=(1, num_heads, L)) if has_attention else None
    dst.create_dataset("episode", data=np.asarray(episode, np.int32))
    dst.create_dataset("step", data=np.asarray(step, np.int32))
    return g, t, a


def write_attrs(attrs: Any, pvr: Any, source_attrs: Any) -> None:
    """A cache's attributes from the PVR that made it and the attributes of its source file."""
    import afa

    src = plain_attrs(source_attrs)
    attrs["pvr"] = pvr.name
    attrs["label"] = pvr.label
    attrs["random_init"] = bool(pvr.random_init)
    attrs["embed_dim"] = int(pvr.embed_dim)
    attrs["grid"] = np.asarray(pvr.grid, dtype=np.int64)
    attrs["num_prefix_tokens"] = int(pvr.num_prefix_tokens)
    attrs["num_heads"] = int(pvr.num_heads)
    attrs["weights_sha256"] = pvr.weights_sha256 or ""
    attrs["preprocessing"] = json.dumps(pvr.preprocessing, sort_keys=True)
    attrs["demos_sha"] = demos_sha(src)
    attrs["task"] = str(src.get("task", ""))
    attrs["camera"] = str(src.get("camera", ""))
    size = src.get("image_size", 0)  # an int (square sim renders) or [H, W] (real cameras)
    attrs["image_size"] = np.asarray(size, dtype=np.int64) if isinstance(size, list | tuple) else int(size)
    attrs["afa_version"] = afa.__version__


def _need(f: Any, path: Any, names: tuple[str, ...]) -> None:
    missing = [k for k in names if k not in f]
    if missing:
        raise ArtifactError(f"{path} has no dataset(s) {missing}; is it a feature cache? {rebuild_hint(path, RULE)}")


def read_header(path: str | os.PathLike) -> FeatureHeader:
    """Decoded attributes and shapes of a cache, reading no arrays (cheap checks before loading)."""
    with open_h5(path, WHAT, RULE) as f:
        _need(f, path, ("global", "episode"))
        return FeatureHeader(
            attrs=_decode(plain_attrs(f.attrs)), n_frames=int(f["global"].shape[0]),
            embed_dim=int(f["global"].shape[1]), num_tokens=int(f["tokens"].shape[1]) if "tokens" in f else None,
            has_tokens="tokens" in f, has_attention="attention" in f,
        )  # fmt: skip


def load_features(path: str | os.PathLike, tokens: bool = True, attention: bool = True) -> FeatureSet:
    """Read a feature cache (``tokens=False`` skips the large token array)."""
    with open_h5(path, WHAT, RULE) as f:
        _need(f, path, ("global", "episode", "step") + (("tokens",) if tokens else ()))
        return FeatureSet(
            global_feat=f["global"][...].astype(np.float32, copy=False),
            tokens=f["tokens"][...].astype(np.float16, copy=False) if tokens else None,
            attention=f["attention"][...] if attention and "attention" in f else None,
            episode=f["episode"][...],
            step=f["step"][...],
            attrs=_decode(plain_attrs(f.attrs)),
        )
