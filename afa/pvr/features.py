"""Stage ``features``: cache a frozen PVR's features of every frame of a source file in HDF5.

Sources: the demonstrations (``results/demos/{task}.h5`` -> ``results/features/{pvr}/{task}.h5``, for
training) and the analysis frames (``results/analysis/frames/{task}.h5`` ->
``results/analysis/features/{pvr}/{task}.h5``, for the attention metrics and figures). The cache's layout,
writer and reader are :mod:`afa.io.features`; frames keep the source's order, and one cache serves every
pooling and seed.

Reading the next batch and writing the previous one run in background threads, overlapping the forward
pass (h5py and torch both release the GIL in their heavy parts). The file is written under a temporary
name and renamed only when complete.
"""

from __future__ import annotations

import logging
import os
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from afa.core.utils import resolve_device
from afa.io import features as features_file
from afa.io.common import ArtifactError, atomic_path, open_h5

log = logging.getLogger(__name__)

__all__ = ["extract_features", "write_features"]


def extract_features(
    pvr_name: str,
    source_path: str | os.PathLike,
    out_path: str | os.PathLike,
    weights_dir: str | os.PathLike = "resources/weights",
    batch_size: int = 32,
    device: str = "auto",
    progress: bool = True,
    source_rule: str = "demos",
) -> Path:
    """Run a frozen PVR over every frame of a source file and write the feature cache.

    Args:
        pvr_name: registry key (``afa.pvr.list_pvrs()``).
        source_path: a demos or analysis-frames file with ``images`` uint8 (N, H, W, 3); an attribute
            ``views`` = k > 1 means each frame is k camera views side by side, encoded view by view.
        out_path: the cache to write.
        weights_dir: folder of weight files (missing or corrupt weights raise before any work).
        batch_size: frames per forward pass. device: "auto" (GPU when there is one), "cpu", "cuda", ...
        progress: show a tqdm bar. source_rule: the rule that makes ``source_path`` (for error messages).
    """
    from afa.pvr import create_pvr
    from afa.pvr.views import with_views

    with open_h5(source_path, "source frames", source_rule) as src:  # a missing or broken source fails here
        views = int(src.attrs.get("views", 1))  # frames of several cameras side by side (afa.pvr.views)
    pvr = with_views(create_pvr(pvr_name, weights_dir=weights_dir, device=resolve_device(device)), views)
    return write_features(pvr, source_path, out_path, batch_size=batch_size, progress=progress, source_rule=source_rule)


def _indices(src: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    episode = src["episode"][:] if "episode" in src else (src["rollout"][:] if "rollout" in src else np.zeros(n))
    step = src["step"][:] if "step" in src else np.zeros(n)
    return episode.astype(np.int32), step.astype(np.int32)


def write_features(pvr: Any, source_path: str | os.PathLike, out_path: str | os.PathLike, batch_size: int = 32,
                   progress: bool = True, source_rule: str = "demos") -> Path:
    """The extraction loop of :func:`extract_features` for an already built PVR (also used by bench/)."""
    import h5py
    import torch
    from tqdm.auto import tqdm

    batch_size = max(1, int(batch_size))
    with open_h5(source_path, "source frames", source_rule) as src, atomic_path(out_path) as tmp, h5py.File(tmp, "w") as dst:
        images = src["images"]
        n = images.shape[0]
        if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
            raise ArtifactError(f"{source_path}: 'images' must be uint8 (N, H, W, 3), got {images.dtype} {images.shape}")
        g_ds, t_ds, a_ds = features_file.create_datasets(dst, n, pvr.num_tokens, pvr.embed_dim, pvr.num_heads,
                                                         pvr.has_attention, *_indices(src, n))  # fmt: skip
        features_file.write_attrs(dst.attrs, pvr, src.attrs)

        def read(i: int) -> np.ndarray:
            return images[i : min(i + batch_size, n)]

        def write(i: int, g: np.ndarray, t: np.ndarray, a: np.ndarray | None) -> None:
            g_ds[i : i + len(g)], t_ds[i : i + len(g)] = g, t
            if a_ds is not None:
                a_ds[i : i + len(g)] = a

        starts = list(range(0, n, batch_size))
        with ThreadPoolExecutor(1) as reader, ThreadPoolExecutor(1) as writer, tqdm(
            total=n, desc=f"features {pvr.name}", unit="frame", disable=not progress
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
    log.info("%s: %d frames of %s -> %s", pvr.name, n, source_path, out_path)
    return Path(out_path)
