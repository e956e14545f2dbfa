"""Benchmark of the training stage (self-contained: writes its own synthetic feature cache).

1. Cache vs memory: steps/s of ``load_training_data`` + ``fit`` reading the HDF5 cache, against the same
   ``fit`` loop on tensors made in memory (goal: ratio >= 0.9). The cache is read once, so the ratio
   is the load time amortised over the run; the per-step rate itself is reported too.
   On a shared machine the two runs see different loads; the "loop share" column (1 - load / total of the
   cache run itself) is the same ratio free of that noise, since after the load both run the same loop.
2. Multi-seed: 5 seeds stacked in one process (``train_policies`` with 5 seeds) against one process per
   seed (5 fresh ``python`` processes run one after another, each importing torch and reading the cache,
   as 5 Snakemake jobs would), plus the in-process sequential loop to separate the two effects.

Usage: python bench/bench_train.py [--steps 20] [--frames 500] [--threads 2] [--poolings global,ss,tl,afa]
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import torch

from afa.policy.train import TrainConfig, TrainData, fit, load_training_data, train_policies

# ViT-B/16, EfficientNet-Lite0 and ResNet-50 token maps at 224 px
SIZES = {"vitb": (768, (14, 14)), "effnet": (1280, (7, 7)), "r50": (2048, (7, 7))}
SEEDS = [0, 1, 2, 3, 4]


def write_cache(folder: Path, c: int, grid: tuple[int, int], frames: int, ep_len: int = 50) -> tuple[Path, Path]:
    rng = np.random.default_rng(0)
    L = grid[0] * grid[1]
    episode = (np.arange(frames) // ep_len).astype(np.int32)
    feat, demos = folder / "features.h5", folder / "demos.h5"
    with h5py.File(feat, "w") as f:
        tok = f.create_dataset("tokens", (frames, L, c), dtype="float16", chunks=(1, L, c))
        for s in range(0, frames, 100):
            tok[s : s + 100] = rng.normal(size=(min(100, frames - s), L, c)).astype(np.float16)
        f["global"] = rng.normal(size=(frames, c)).astype(np.float32)
        f["episode"], f["step"] = episode, (np.arange(frames) % ep_len).astype(np.int32)
        f.attrs.update(pvr="bench", embed_dim=c, grid=np.array(grid), random_init=True)
    with h5py.File(demos, "w") as d:
        d["proprio"] = rng.normal(size=(frames, 4)).astype(np.float32)
        d["actions"] = np.tanh(rng.normal(size=(frames, 4))).astype(np.float32)
        d["episode"] = episode
        d.attrs["task"] = "bench"
    return feat, demos


def in_memory(c: int, grid: tuple[int, int], frames: int, ep_len: int = 50) -> TrainData:
    g = torch.Generator().manual_seed(0)
    L = grid[0] * grid[1]
    return TrainData(
        global_feat=torch.randn(frames, c, generator=g),
        tokens=torch.randn(frames, L, c, generator=g).half(),
        proprio=torch.randn(frames, 4, generator=g),
        actions=torch.randn(frames, 4, generator=g).tanh(),
        episode=np.arange(frames) // ep_len,
        grid=grid,
        num_tokens=L,
    )


_PROC_CODE = (
    "import sys, torch; torch.set_num_threads(int(sys.argv[5]));"
    "from afa.policy.train import TrainConfig, train_policies;"
    "cfg = TrainConfig(steps=int(sys.argv[4]), batch_size=128, warmup_steps=0,"
    " eval_every=int(sys.argv[4]));"
    "train_policies(sys.argv[1], sys.argv[2], sys.argv[3], [int(sys.argv[6])], cfg, [sys.argv[7]], progress=False)"
)


def bench_one(feat: Path, demos: Path, mem: TrainData, pooling: str, cfg: TrainConfig, args, tmp: Path) -> dict:
    warm = TrainConfig(steps=2, warmup_steps=0, batch_size=128, device=cfg.device)
    fit(mem, pooling, [0], warm, progress=False)  # warm-up
    t = time.perf_counter()
    fit(mem, pooling, [0], cfg, progress=False)
    t_mem = time.perf_counter() - t

    t = time.perf_counter()
    data = load_training_data(feat, demos, need_tokens=pooling != "global")
    t_load = time.perf_counter() - t
    fit(data, pooling, [0], cfg, progress=False)
    t_cache = time.perf_counter() - t
    del data

    t = time.perf_counter()
    train_policies(feat, demos, pooling, SEEDS, cfg, [tmp / pooling / f"seed{s}" for s in SEEDS], progress=False,
                   stacked=True)
    t_stacked = time.perf_counter() - t

    t = time.perf_counter()
    fit(mem, pooling, SEEDS, cfg, stacked=False, progress=False)
    t_loop = time.perf_counter() - t

    t_proc = math.nan
    if not args.skip_processes:
        t = time.perf_counter()
        for s in SEEDS:
            subprocess.run([sys.executable, "-c", _PROC_CODE, str(feat), str(demos), pooling, str(cfg.steps),
                            str(args.threads), str(s), str(tmp / "proc" / pooling / f"seed{s}")], check=True)
        t_proc = time.perf_counter() - t
    return dict(r_mem=cfg.steps / t_mem, r_cache=cfg.steps / t_cache, t_load=t_load, t_stacked=t_stacked,
                t_loop=t_loop, t_proc=t_proc)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--poolings", default="global,ss,tl,afa")
    ap.add_argument("--sizes", default=",".join(SIZES))
    ap.add_argument("--skip-processes", action="store_true", help="skip the one-process-per-seed runs")
    ap.add_argument("--device", default="cpu", help="training device (cpu, cuda, cuda:N)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = TrainConfig(steps=args.steps, batch_size=128, warmup_steps=0, eval_every=args.steps,
                      device=args.device)
    print(f"torch {torch.__version__}, {args.device}, {args.threads} threads, batch 128, {args.steps} steps, {args.frames} frames")
    print("| size | pooling | steps/s memory | steps/s cache (incl. load) | load s | ratio | "
          "loop share of cache run | 5 seeds stacked s | 5 seeds in-process loop s | 5 processes s | "
          "speedup stacked vs processes |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for size in args.sizes.split(","):
        c, grid = SIZES[size]
        with tempfile.TemporaryDirectory() as tmp:
            feat, demos = write_cache(Path(tmp), c, grid, args.frames)
            mem = in_memory(c, grid, args.frames)
            for pooling in args.poolings.split(","):
                r = bench_one(feat, demos, mem, pooling, cfg, args, Path(tmp))
                print(f"| {size} C={c} L={grid[0] * grid[1]} | {pooling} | {r['r_mem']:.2f} | {r['r_cache']:.2f} | {r['t_load']:.2f} | "
                      f"{r['r_cache'] / r['r_mem']:.2f} | {1 - r['t_load'] * r['r_cache'] / cfg.steps:.2f} | {r['t_stacked']:.1f} | {r['t_loop']:.1f} | "
                      f"{r['t_proc']:.1f} | {r['t_proc'] / r['t_stacked']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
