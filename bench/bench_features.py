"""Feature extraction throughput against the bare model forward, and bytes per frame of the cache.

    python bench/bench_features.py [--pvrs efficientnet_lite0 random_vit_t16] [--frames 128] [--batch-size 32]

Makes its own demos-like HDF5 input (random 224 x 224 images, gzip, chunked per frame, as the
demos rule writes them). "bare" = ``model.forward_features`` on an already preprocessed float batch of
the same size on the same device; "extract" = the whole stage loop (HDF5 read + decompress,
preprocessing, forward, global/tokens/attention to CPU, float16 HDF5 write), model build excluded.
Prints one row per PVR with the ratio extract / bare (goal >= 0.9). Both are measured after a warm-up,
alternately, and the best of ``--repeats`` runs of each is kept (CPU timings on a shared machine drift).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import torch

from afa.pvr import create_pvr
from afa.pvr.features import write_features


def make_demos(path: Path, n: int, size: int = 224) -> None:
    rng = np.random.default_rng(0)
    with h5py.File(path, "w") as f:
        ds = f.create_dataset("images", (n, size, size, 3), np.uint8, chunks=(1, size, size, 3), compression="gzip")
        for i in range(0, n, 32):
            ds[i : i + 32] = rng.integers(0, 256, (min(32, n - i), size, size, 3), dtype=np.uint8)
        f.create_dataset("episode", data=np.zeros(n, np.int32))
        f.create_dataset("step", data=np.arange(n, dtype=np.int32))
        f.attrs.update(task="bench", camera="corner", image_size=size)  # recorded in the cache, as from demos


def bare_fps(pvr, n: int, batch_size: int, device: str) -> float:
    x = pvr.preprocess(torch.randint(0, 256, (batch_size, 224, 224, 3), dtype=torch.uint8))
    with torch.inference_mode():
        pvr.model.forward_features(x)  # warm-up
        _sync(device)
        t = time.perf_counter()
        done = 0
        while done < n:
            pvr.model.forward_features(x)
            done += batch_size
        _sync(device)
    return done / (time.perf_counter() - t)


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pvrs", nargs="+", default=["efficientnet_lite0", "random_vit_t16"])
    p.add_argument("--frames", type=int, default=128)
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    print(f"device={args.device} threads={torch.get_num_threads()} frames={args.frames} batch={args.batch_size}")
    print(f"{'pvr':<20} {'bare f/s':>9} {'extract f/s':>11} {'ratio':>6} {'bytes/frame':>12}")
    with tempfile.TemporaryDirectory() as d:
        demos = Path(d) / "demos.h5"
        make_demos(demos, args.frames)
        for name in args.pvrs:
            pvr = create_pvr(name, device=args.device)
            out = Path(d) / f"{name}.h5"
            write_features(pvr, demos, Path(d) / "warmup.h5", batch_size=args.batch_size, progress=False)
            bare = ext = 0.0
            for _ in range(args.repeats):
                bare = max(bare, bare_fps(pvr, args.frames, args.batch_size, args.device))
                t = time.perf_counter()
                write_features(pvr, demos, out, batch_size=args.batch_size, progress=False)
                _sync(args.device)
                ext = max(ext, args.frames / (time.perf_counter() - t))
            bpf = os.path.getsize(out) / args.frames
            print(f"{name:<20} {bare:>9.1f} {ext:>11.1f} {ext / bare:>6.2f} {bpf:>12,.0f}")


if __name__ == "__main__":
    main()
