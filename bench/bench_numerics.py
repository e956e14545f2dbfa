"""What the pinned numeric mode (numerics.mode: avx2) costs against each library's automatic choice, per stage.

Each stage's heavy loop runs in a fresh process (the variables act when a library loads, as in a job), under
the pinned environment (afa.core.numerics.PINNED) and under the automatic one (those variables removed),
interleaved: pinned, auto, pinned, auto, ... The figure is the ratio of the best times (pinned / auto), and
each stage's output is hashed, to show whether the two modes computed the same bits on this machine.

Stages (what a job of the rule spends its time on):
  render     MetaWorld frames at 224 px (demos, evaluation): 30 in-domain frames + 5 of the lighting scene
  features   EfficientNet-Lite0 and ViT-Ti/16 forward, 64 frames at batch 32, 2 threads (features)
  train      SS and AFA at EfficientNet-Lite0's size (C=1280, 7 x 7), batch 128, 1 thread (train): 30 steps,
             or $BENCH_TRAIN_STEPS
  stats      numpy: 2,000 bootstrap resamples of 400 values, sorted, with exp/log (report, analysis)

Usage: MUJOCO_GL=egl python bench/bench_numerics.py [--repeats 3] [--stages render,features,train,stats]
       [--modes pinned,auto[,default][,VAR=VALUE...]]   (default: ATEN_CPU_CAPABILITY=default unpinned, a machine
       without AVX2; VAR=VALUE: that one switch over the automatic choice, e.g. ONEDNN_MAX_CPU_ISA=SSE41)
With --modes auto,VAR=VALUE,... and --repeats 1 it is the switch table of docs/reproducibility.md: the "same bits"
column names each mode's digest.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time

from afa.core.numerics import PINNED

STAGES = ("render", "features", "train", "stats")


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(a.tobytes())
    return h.hexdigest()[:12]


def stage_render() -> str:
    import warnings

    import numpy as np

    from afa.core.utils import set_threads

    set_threads(1)
    from afa.sim.metaworld import EnvConfig, VisuomotorEnv
    from afa.sim.metaworld.perturb import sample_scene

    warnings.filterwarnings("ignore")
    cfg = EnvConfig("button-press-wall-v3", image_size=224, shadows=False)
    frames = []
    with VisuomotorEnv(cfg) as env:
        env.reset("eval", 0)
        zero = np.zeros(4, np.float32)
        for _ in range(30):
            env._env.step(zero)
            frames.append(np.ascontiguousarray(env.render()))
        env.apply_scene(sample_scene("lighting", cfg.task, 0, 0))
        frames += [np.ascontiguousarray(env.render()) for _ in range(5)]
    return _digest(*frames)


def stage_features() -> str:
    import torch

    from afa.core.utils import set_threads

    set_threads(2)
    from afa.pvr import create_pvr

    g = torch.Generator().manual_seed(0)
    images = (torch.rand(64, 224, 224, 3, generator=g) * 255).to(torch.uint8)
    outs = []
    for name in ("efficientnet_lite0", "random_vit_t16"):
        pvr = create_pvr(name).eval()
        with torch.no_grad():
            for batch in images.split(32):
                outs += [t.contiguous().numpy() for t in pvr(batch) if isinstance(t, torch.Tensor)]
    return _digest(*outs)


def stage_train() -> str:
    import numpy as np
    import torch

    from afa.core.utils import set_threads

    set_threads(1)
    from afa.policy.train import TrainConfig, TrainData, fit

    g = torch.Generator().manual_seed(0)
    frames, c, grid = 400, 1280, (7, 7)
    data = TrainData(
        global_feat=torch.randn(frames, c, generator=g),
        tokens=torch.randn(frames, grid[0] * grid[1], c, generator=g).half(),
        proprio=torch.randn(frames, 4, generator=g),
        actions=torch.randn(frames, 4, generator=g).tanh(),
        episode=np.arange(frames) // 50,
        grid=grid,
        num_tokens=grid[0] * grid[1],
    )
    cfg = TrainConfig(steps=int(os.environ.get("BENCH_TRAIN_STEPS", 30)), batch_size=128, warmup_steps=0)
    states = []
    for pooling in ("ss", "afa"):
        for result in fit(data, pooling, [0], cfg, progress=False):
            states += [p.detach().contiguous().numpy() for p in result.policy.parameters()]
    return _digest(*states)


def stage_stats() -> str:
    import numpy as np

    rng = np.random.default_rng(0)
    x = rng.random(400)
    idx = rng.integers(0, x.size, size=(2000, x.size))
    boot = np.sort(np.log1p(np.exp(x[idx])), axis=1)
    iqm = boot[:, 100:300].mean(axis=1)
    return _digest(np.sort(iqm), np.percentile(iqm, [2.5, 97.5]))


def _env(mode: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in PINNED}
    if mode == "pinned":
        env.update(PINNED)
    elif mode == "default":
        env["ATEN_CPU_CAPABILITY"] = "default"
    elif "=" in mode:  # one switch over the automatic choice, e.g. MKL_CBWR=COMPATIBLE
        var, _, value = mode.partition("=")
        env[var] = value
    return env


def _child(stage: str) -> None:
    fn = globals()[f"stage_{stage}"]
    t = time.perf_counter()
    digest = fn()
    print(json.dumps({"seconds": time.perf_counter() - t, "digest": digest}))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--stages", default=",".join(STAGES))
    p.add_argument("--modes", default="pinned,auto")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        _child(args.child)
        return
    modes = args.modes.split(",")
    print(f"{'stage':<10} " + " ".join(f"{m + ' best s':>14}" for m in modes) + "  ratio pinned/auto  same bits")
    for stage in args.stages.split(","):
        times: dict[str, list[float]] = {m: [] for m in modes}
        digests: dict[str, set[str]] = {m: set() for m in modes}
        for _ in range(args.repeats):
            for mode in modes:  # interleaved, so that the machine's load falls on every mode alike
                out = subprocess.run(
                    [sys.executable, __file__, "--child", stage],
                    env=_env(mode),
                    capture_output=True,
                    text=True,
                    check=True,
                )
                r = json.loads(out.stdout.strip().splitlines()[-1])
                times[mode].append(r["seconds"])
                digests[mode].add(r["digest"])
        best = {m: min(t) for m, t in times.items()}
        ratio = best["pinned"] / best["auto"] if {"pinned", "auto"} <= set(best) else float("nan")
        same = len({d for m in modes for d in digests[m]}) == 1
        row = " ".join(f"{best[m]:14.2f}" for m in modes)
        detail = "yes" if same else "no: " + ", ".join(f"{m} {'/'.join(sorted(d))}" for m, d in digests.items())
        print(f"{stage:<10} {row}  {ratio:17.3f}  {detail}", flush=True)


if __name__ == "__main__":
    main()
