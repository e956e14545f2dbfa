"""A multi-seed training job on 1 thread against the same job on N threads (the seeds in worker processes).

``afa.policy.parallel_seeds.train_seeds`` on a synthetic cache at the SO-101 twin's token map (EfficientNet-Lite0:
C = 1280 on 7 x 7, batch 64, the paper's MLP), in one process after the other: ``threads=1`` (the seeds one
after another in this process) and ``threads=N`` (min(N, seeds) worker processes, one torch thread each).
Prints the wall seconds of each, the speed-up, and whether every seed's weights came out the same bits.

Usage: python bench/bench_parallel_seeds.py [--seeds 3] [--steps 300] [--threads 2] [--pooling afa]

Not a timed test; on a machine shared with other work the speed-up is a lower bound.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from afa.core.numerics import apply_numeric_mode

apply_numeric_mode("avx2")  # the workflow's default numeric mode, before numpy or torch is imported

import torch  # noqa: E402
import yaml  # noqa: E402
from bench_train import write_cache  # noqa: E402  (bench/ is the script's folder)

from afa.core.config import TrainConfig  # noqa: E402
from afa.policy.model import load_policy  # noqa: E402
from afa.policy.parallel_seeds import train_seeds  # noqa: E402

PARAMS = yaml.safe_load((Path(__file__).resolve().parents[1] / "config.yaml").read_text())["pooling_params"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--pooling", default="afa")
    ap.add_argument("--frames", type=int, default=1000)
    args = ap.parse_args()
    cfg = TrainConfig(steps=args.steps, batch_size=64, lr=3e-4, warmup_steps=min(200, args.steps), hidden=(256, 256, 256),
                      eval_every=max(1, args.steps // 4), device="cpu")  # fmt: skip
    seeds = list(range(args.seeds))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        feat, demos = write_cache(tmp, 1280, (7, 7), args.frames)
        seconds, outs = {}, {}
        for threads in (1, args.threads):
            outs[threads] = [tmp / f"t{threads}" / f"seed{s}" for s in seeds]
            t0 = time.perf_counter()
            train_seeds(feat, demos, args.pooling, seeds, cfg, outs[threads], threads=threads,
                        pooling_params=PARAMS.get(args.pooling, {}))  # fmt: skip
            seconds[threads] = time.perf_counter() - t0
        same = True
        for a, b in zip(outs[1], outs[args.threads]):
            sa, sb = load_policy(a / "policy.pt")[0].state_dict(), load_policy(b / "policy.pt")[0].state_dict()
            same &= all(torch.equal(sa[k], sb[k]) for k in sa)
    print(f"{args.pooling}, C=1280 7x7, batch 64, {args.seeds} seeds x {args.steps} steps: "
          f"1 thread {seconds[1]:.1f} s, {args.threads} threads ({min(args.threads, args.seeds)} workers) "
          f"{seconds[args.threads]:.1f} s = {seconds[1] / seconds[args.threads]:.2f} x; same bits: {same}")  # fmt: skip


if __name__ == "__main__":
    main()
