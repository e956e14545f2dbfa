"""What bounds a training step: afa's loop against a minimal reference of the same maths and against the FLOPs.

For each pooling at the default run's two token maps (EfficientNet-Lite0: C = 1280 on 7 x 7; the ViT-Ti/16
control: C = 192 on 14 x 14), batch 128, the paper's MLP (3 x 256), one thread (what a train job gets), in one
process:

  afa loop     ``afa.policy.train.fit``'s step: gather the batch, forward, MSE, backward, Adam
  reference    the same step written plainly (the same modules called directly on a pre-gathered batch, one
               torch.optim.Adam): what the maths costs without afa's loop around it
  gather       the batch gather alone (float32 tokens: the default run's caches are cast once)
  FLOP floor   the step's FLOPs (torch.utils.flop_counter, forward + backward) at this core's measured
               matrix-multiply rate (a 1024^3 float32 matmul, one thread)
  top ops      the three ATen ops with the most self time in the reference step (torch.profiler)

``--einsum`` adds the row ``afa-einsum``: AFA written as before issue 41 (three einsums, autograd's backward),
the before of its kernels; ``--repeats N`` times every row N times, alternating the rows, and keeps the fastest
(on a loaded machine the rows' ratios are then comparable; their absolute milliseconds are not).

Usage: python bench/bench_train_floor.py [--steps 30] [--frames 700] [--poolings global,ss,tl,afa] [--einsum]
       [--repeats 1]

Prints a markdown table; the ratio columns are the ones to keep (bench/README.md). Not a timed test.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import yaml

from afa.core.numerics import apply_numeric_mode

apply_numeric_mode("avx2")  # the workflow's default numeric mode, before numpy or torch is imported

import numpy as np  # noqa: E402
import torch  # noqa: E402

from afa.core.utils import set_threads  # noqa: E402

set_threads(1)

from bench_train import in_memory  # noqa: E402  (bench/ is the script's folder)

from afa.policy.seeds import make_strategy  # noqa: E402
from afa.policy.train import TrainConfig, TrainData, _init_policies, _Inputs  # noqa: E402

SIZES = {"EfficientNet-Lite0": (1280, (7, 7)), "ViT-Ti/16": (192, (14, 14))}  # the default run's token maps
PARAMS = yaml.safe_load((Path(__file__).resolve().parents[1] / "config.yaml").read_text())["pooling_params"]
PARAMS["global"] = {}


def _afa_einsum_pool(self, tokens, global_feat):
    """AttentiveFeatureAggregation.pool before issue 41 (commit 02369cb), copied: the before of its kernels."""
    nh, d, c = self.num_heads, self.head_dim, self.in_features
    q = self.query.view(nh, d)
    u = torch.einsum("hd,hdc->hc", q, self.key.weight.view(nh, d, c))
    qb = (q * self.key.bias.view(nh, d)).sum(-1)
    attn = torch.softmax((torch.einsum("...lc,hc->...hl", tokens, u) + qb[:, None]) * self.scale, dim=-1)
    pooled = torch.einsum("...hl,...lc->...hc", attn, tokens)
    out = torch.einsum("...hc,hdc->...hd", pooled, self.value.weight.view(nh, d, c)) + self.value.bias.view(nh, d)
    return out.flatten(-2), attn


def matmul_rate(n: int = 1024, reps: int = 5) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    a @ b
    t = time.perf_counter()
    for _ in range(reps):
        a @ b
    return 2 * n**3 * reps / (time.perf_counter() - t)


def per_step(fn, steps: int) -> float:
    fn(0)
    t = time.perf_counter()
    for s in range(steps):
        fn(s)
    return (time.perf_counter() - t) / steps


def _policies(data: TrainData, row: str, cfg: TrainConfig, frames: np.ndarray) -> list:
    pooling = row.removesuffix("-einsum")
    pols = _init_policies(data, pooling, PARAMS[pooling], [0], cfg, frames, torch.device("cpu"), "none")
    if row.endswith("-einsum"):  # this instance only: the before of the kernels
        pols[0].pooling.pool = _afa_einsum_pool.__get__(pols[0].pooling)
    return pols


def measure(data: TrainData, row: str, cfg: TrainConfig, idx: torch.Tensor, steps: int, rate: float) -> tuple:
    """One table row: the afa loop, the plain reference, the gather, the FLOP floor and the top ops."""
    from torch.profiler import ProfilerActivity, profile
    from torch.utils.flop_counter import FlopCounterMode

    frames = np.arange(len(data.actions))
    pols = _policies(data, row, cfg, frames)
    inputs = _Inputs(data, pols[0].pooling.uses_tokens, torch.device("cpu"), pols[0])
    strategy = make_strategy(pols, 1e-3, 0.0, False)
    t_loop = per_step(lambda s: strategy.step([inputs.gather(idx[s])], 1e-3), steps)
    t_gather = per_step(lambda s: inputs.gather(idx[s]), steps)
    policy = _policies(data, row, cfg, frames)[0]
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    batches = [inputs.gather(idx[s]) for s in range(steps + 1)]

    def ref(s: int) -> None:
        tok, g, p, a = batches[s]
        loss = ((policy(tok, g, p) - a) ** 2).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    t_ref = per_step(ref, steps)
    with FlopCounterMode(display=False) as fc:
        ref(0)
    flops = fc.get_total_flops()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for s in range(min(5, steps + 1)):
            ref(s)
    ops = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)
    total = sum(e.self_cpu_time_total for e in ops)
    top = ", ".join(f"{e.key.removeprefix('aten::')} {e.self_cpu_time_total / total:.0%}" for e in ops[:3])
    return t_loop, t_ref, t_gather, flops, top


def row_text(data: TrainData, row: str, best: tuple, rate: float) -> str:
    t_loop, t_ref, t_gather, flops, top = best
    floor = flops / rate
    c, grid = data.global_feat.shape[1], data.grid
    return (f"| C={c} L={grid[0] * grid[1]} | {row} | {t_loop * 1e3:.1f} | {t_ref * 1e3:.1f} | {t_loop / t_ref:.2f} | "
            f"{t_gather * 1e3:.1f} | {flops / 1e9:.2f} | {floor * 1e3:.1f} | {t_ref / floor:.1f} | {top} |")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--frames", type=int, default=700)
    ap.add_argument("--poolings", default="global,ss,tl,afa")
    ap.add_argument("--einsum", action="store_true", help="add the row afa-einsum (AFA before issue 41)")
    ap.add_argument("--repeats", type=int, default=1, help="time every row this often, alternating; keep the best")
    args = ap.parse_args()
    rows = args.poolings.split(",") + (["afa-einsum"] if args.einsum else [])
    rate = max(matmul_rate() for _ in range(args.repeats))
    print(f"torch {torch.__version__}, 1 thread, batch 128, MLP 3 x 256; matmul rate {rate / 1e9:.1f} GFLOP/s")
    print("| tokens | pooling | afa loop ms/step | reference ms/step | loop / reference | gather ms | "
          "GFLOP/step | FLOP floor ms | reference / floor | top ops (share of reference) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    cfg = TrainConfig(steps=args.steps, batch_size=128, hidden=[256, 256, 256], warmup_steps=0, eval_every=10**9)
    for c, grid in SIZES.values():
        data = in_memory(c, grid, args.frames)
        idx = torch.randint(args.frames, (args.steps + 1, 128), generator=torch.Generator().manual_seed(1))
        best: dict[str, tuple] = {}
        for _ in range(args.repeats):
            for row in rows:
                m = measure(data, row, cfg, idx, args.steps, rate)
                best[row] = m if row not in best or m[1] < best[row][1] else best[row]
        for row in rows:
            print(row_text(data, row, best[row], rate), flush=True)


if __name__ == "__main__":
    main()
