"""Stage `features`: cache a PVR's features of a task's demonstrations in HDF5.

``results/features/{pvr}/{task}.h5`` (layout in docs/design.md): ``global`` float32 (N, C); ``tokens``
float16 (N, L, C) chunked per frame; ``attention`` float16 (N, heads, L) for ViTs; ``episode``, ``step``
int32 (N,); attributes record the PVR, its weights' sha256, its preprocessing and the demos' attrs hash.
Frames are in the demos file's order. One cache serves every pooling and seed.

Reading the next batch and writing the previous one run in background threads, overlapping the
forward pass (h5py and torch both release the GIL in their heavy parts). The file is written under a
temporary name and renamed only when complete (``afa.io.atomic_path``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from afa.io import atomic_path, plain_value, require_file
from afa.utils import resolve_device

log = logging.getLogger(__name__)

__all__ = ["FeatureSet", "extract_features", "write_features", "load_features", "demos_sha"]


@dataclass
class FeatureSet:
    """A feature cache in memory.

    Attributes:
        global_feat: float32 (N, C); tokens: float16 (N, L, C) (or None if not loaded);
        attention: float16 (N, heads, L) or None (CNNs); episode, step: int32 (N,);
        attrs: the file's attributes (``preprocessing`` parsed from JSON, ``grid`` a tuple,
        ``weights_sha256`` None for random weights).
    """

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
    def grid(self) -> tuple[int, int]:
        return tuple(self.attrs["grid"])

    @property
    def random_init(self) -> bool:
        return bool(self.attrs["random_init"])

    def __len__(self) -> int:
        return len(self.global_feat)


def demos_sha(attrs: Any) -> str:
    """sha256 of a demos file's attributes (sorted JSON): ties a cache to the demos that made it."""
    plain = {k: plain_value(v) for k, v in attrs.items()}
    return hashlib.sha256(json.dumps(plain, sort_keys=True, default=str).encode()).hexdigest()


def extract_features(
    pvr_name: str,
    demos_path: str | os.PathLike,
    out_path: str | os.PathLike,
    weights_dir: str | os.PathLike = "resources/weights",
    batch_size: int = 32,
    device: str = "auto",
    progress: bool = True,
) -> Path:
    """Run a frozen PVR over every frame of a demos file and write the feature cache.

    Args:
        pvr_name: registry key (``afa.pvr.list_pvrs()``).
        demos_path: ``results/demos/{task}.h5`` with ``images`` uint8 (N, H, W, 3).
        out_path: ``results/features/{pvr}/{task}.h5``.
        weights_dir: folder of weight files (missing or corrupt weights raise before any work).
        batch_size: frames per forward pass.
        device: "auto" (GPU when there is one), "cpu", "cuda", ...
        progress: show a tqdm bar.

    Returns:
        ``out_path``.
    """
    from afa.pvr import create_pvr

    demos_path = require_file(demos_path, "the `demos` rule (afa.demos.generate_demos)")
    pvr = create_pvr(pvr_name, weights_dir=weights_dir, device=resolve_device(device))
    return write_features(pvr, demos_path, out_path, batch_size=batch_size, progress=progress)


def write_features(
    pvr: Any, demos_path: str | os.PathLike, out_path: str | os.PathLike, batch_size: int = 32, progress: bool = True
) -> Path:
    """The extraction loop of ``extract_features`` for an already built PVR (also used by bench/)."""
    import torch
    from tqdm.auto import tqdm

    pvr_name = pvr.name
    batch_size = max(1, int(batch_size))

    with h5py.File(demos_path, "r") as src, atomic_path(out_path) as tmp, h5py.File(tmp, "w") as dst:
        images = src["images"]
        n = images.shape[0]
        if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
            raise ValueError(f"{demos_path}: 'images' must be uint8 (N, H, W, 3), got {images.dtype} {images.shape}")
        L, C = pvr.num_tokens, pvr.embed_dim
        g_ds = dst.create_dataset("global", (n, C), dtype="float32")
        t_ds = dst.create_dataset("tokens", (n, L, C), dtype="float16", chunks=(1, L, C))
        a_ds = (
            dst.create_dataset("attention", (n, pvr.num_heads, L), dtype="float16", chunks=(1, pvr.num_heads, L))
            if pvr.has_attention
            else None
        )
        for key in ("episode", "step"):
            data = src[key][:].astype(np.int32) if key in src else np.zeros(n, np.int32)
            dst.create_dataset(key, data=data)
        _write_attrs(dst.attrs, pvr, src.attrs)

        def read(i: int) -> np.ndarray:
            return images[i : min(i + batch_size, n)]

        def write(i: int, g: np.ndarray, t: np.ndarray, a: np.ndarray | None) -> None:
            j = i + len(g)
            g_ds[i:j] = g
            t_ds[i:j] = t
            if a_ds is not None:
                a_ds[i:j] = a

        starts = list(range(0, n, batch_size))
        with ThreadPoolExecutor(1) as reader, ThreadPoolExecutor(1) as writer, tqdm(
            total=n, desc=f"features {pvr_name}", unit="frame", disable=not progress
        ) as bar:
            pending: Future | None = reader.submit(read, starts[0]) if starts else None
            written: Future | None = None
            for k, i in enumerate(starts):
                batch = pending.result()
                pending = reader.submit(read, starts[k + 1]) if k + 1 < len(starts) else None
                with torch.inference_mode():
                    out = pvr.encode(torch.from_numpy(batch))
                    g = out.global_feat.float().cpu().numpy()
                    t = out.tokens.half().cpu().numpy()
                    a = None if out.attention is None else out.attention.half().cpu().numpy()
                if written is not None:
                    written.result()  # keep at most one batch in flight; re-raises write errors
                written = writer.submit(write, i, g, t, a)
                bar.update(len(batch))
            if written is not None:
                written.result()
    log.info("%s: %d frames of %s -> %s", pvr_name, n, demos_path, out_path)
    return Path(out_path)


def _write_attrs(attrs: Any, pvr: Any, demos_attrs: Any) -> None:
    import afa

    attrs["pvr"] = pvr.name
    attrs["label"] = pvr.label
    attrs["random_init"] = bool(pvr.random_init)
    attrs["embed_dim"] = int(pvr.embed_dim)
    attrs["grid"] = np.asarray(pvr.grid, dtype=np.int64)
    attrs["num_prefix_tokens"] = int(pvr.num_prefix_tokens)
    attrs["num_heads"] = int(pvr.num_heads)
    attrs["weights_sha256"] = pvr.weights_sha256 or ""
    attrs["preprocessing"] = json.dumps(pvr.preprocessing, sort_keys=True)
    attrs["demos_sha"] = demos_sha(demos_attrs)
    attrs["task"] = str(demos_attrs.get("task", ""))
    attrs["afa_version"] = afa.__version__


def load_features(path: str | os.PathLike, tokens: bool = True) -> FeatureSet:
    """Read a feature cache (``tokens=False`` skips the large token array)."""
    path = require_file(path, "the `features` rule (afa.features.extract_features)")
    with h5py.File(path, "r") as f:
        attrs: dict[str, Any] = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        attrs["preprocessing"] = json.loads(attrs["preprocessing"])
        attrs["grid"] = tuple(int(x) for x in attrs["grid"])
        attrs["random_init"] = bool(attrs["random_init"])
        attrs["weights_sha256"] = attrs["weights_sha256"] or None
        for k in ("embed_dim", "num_prefix_tokens", "num_heads"):
            attrs[k] = int(attrs[k])
        return FeatureSet(
            global_feat=f["global"][:],
            tokens=f["tokens"][:] if tokens else None,
            attention=f["attention"][:] if "attention" in f else None,
            episode=f["episode"][:],
            step=f["step"][:],
            attrs=attrs,
        )


