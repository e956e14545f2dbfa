"""Cost per frame of the attention analysis against the PVR forward alone (random-weight models, CPU).

    python bench/bench_analysis.py [--pvr random_vit_t16] [--frames 32] [--size 224] [--sam2]

The PVR runs once per frame in the ``frame_features`` rule (its forward also returns the CLS attention of
ViTs); the analysis reads that cache. Parts timed per frame: the PVR forward (``encode``), reading the cache
back (``load_features``, tokens included), the AFA query attention of a policy on the cached tokens
(``frame_attention``), the metrics (upsampling, mass, entropy, top-90 % Jaccard on the mean map and per head),
and optionally SAM2 (random weights: the cost is that of the real model) on one image. Simulator masks come
with the frames (rendered once by ``make_analysis_frames``), so they cost nothing here. Prints seconds per
frame and ratios to the PVR forward.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import torch

from afa.analysis.metrics import _per_frame_metrics
from afa.io.features import load_features
from afa.policy.attention import frame_attention
from afa.policy.model import Policy
from afa.policy.pooling import create_pooling
from afa.pvr import create_pvr
from afa.pvr.features import write_features


def timed(fn, reps: int = 2) -> float:
    fn()  # warm-up
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pvr", default="random_vit_t16")
    ap.add_argument("--frames", type=int, default=32)
    ap.add_argument("--size", type=int, default=224)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sam2", action="store_true", help="also time SAM2 (random weights) on one image")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    n, s = args.frames, args.size
    images = rng.integers(0, 256, (n, s, s, 3), dtype=np.uint8)
    masks = np.zeros((n, s, s), np.uint8)
    masks[:, : s // 3, s // 4 : s // 2] = 1
    masks[:, s // 2 : 2 * s // 3, s // 2 : 3 * s // 4] = 2
    distractors = np.zeros((n, s, s), bool)  # a distractor block on the scene (label 0), as the frames files mark it
    distractors[:, 3 * s // 4 :, : s // 4] = True
    proprio = rng.normal(size=(n, 4)).astype(np.float32)
    pvr = create_pvr(args.pvr, pretrained=False)
    policy = Policy(create_pooling("afa", pvr.embed_dim, pvr.grid)).eval()
    grid = tuple(pvr.grid)

    def forward() -> None:
        with torch.inference_mode():
            for i in range(0, n, args.batch):
                pvr.encode(torch.from_numpy(images[i : i + args.batch]))

    with tempfile.TemporaryDirectory() as d:
        frames_path, cache = Path(d) / "frames.h5", Path(d) / "features.h5"
        with h5py.File(frames_path, "w") as f:
            f.create_dataset("images", data=images, chunks=(1, s, s, 3), compression="gzip")
            f["rollout"] = np.zeros(n, np.int32)
            f["step"] = np.arange(n, dtype=np.int32)
            f.attrs.update(task="bench", camera="corner", image_size=s)
        write_features(pvr, frames_path, cache, batch_size=args.batch, progress=False, source_rule="analysis_frames")
        t_load = timed(lambda: load_features(cache)) / n
        feats = load_features(cache)

    def afa_only() -> None:
        frame_attention(feats, "query", policy, proprio, args.batch)

    attn = frame_attention(feats, "query", policy, proprio, args.batch)
    t_fwd = timed(forward) / n
    t_afa = timed(afa_only) / n
    t_metrics = timed(lambda: _per_frame_metrics(attn, masks, grid, 0.9, distractors)) / n
    print(f"PVR {args.pvr} ({'random init' if pvr.random_init else 'pretrained'}), {n} frames {s}x{s}, "
          f"batch {args.batch}, {args.threads} threads, {attn.shape[1]} AFA heads, {attn.shape[2]} tokens")  # fmt: skip
    rows = [("PVR forward (encode, incl. CLS attention)", t_fwd), ("read the cached features (HDF5)", t_load),
            ("AFA query attention (policy forward, cached tokens)", t_afa),
            ("metrics (upsample, mass, entropy, Jaccard, per head)", t_metrics)]  # fmt: skip
    if args.sam2:
        from afa.analysis.sam2 import Sam2Segmenter, prompts_from_sim_mask

        seg = Sam2Segmenter(random_init=True)
        pr = [prompts_from_sim_mask(masks[0])]
        rows.append(("SAM2 masks (set_image + 2 prompts, per frame)", timed(lambda: seg.segment(images[:1], pr), 1)))
    for name, t in rows:
        print(f"  {name:<55s} {t * 1e3:9.2f} ms/frame  {t / t_fwd:7.3f} x forward")
    analysis = t_load + t_afa + t_metrics
    print(f"  {'analysis stage (read + AFA + metrics)':<55s} {analysis * 1e3:9.2f} ms/frame  {analysis / t_fwd:7.3f} x forward")
    total = t_fwd + analysis
    print(f"  {'total with the features (forward + analysis)':<55s} {total * 1e3:9.2f} ms/frame  {total / t_fwd:7.3f} x forward")


if __name__ == "__main__":
    main()
