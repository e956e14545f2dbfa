"""LeRobot baselines against the study's policies: training and closed-loop evaluation speed, in one run.

1. Training. LeRobot's trainer (``lerobot-train`` through ``afa.policy.train_baseline``) on a dataset exported
   from real expert demos, its own per-step timing (``updt_s`` + ``data_s`` of every logged step after the
   first); against ``afa.policy.train.fit`` of PVR+AFA on EfficientNet-Lite0-sized token maps held in memory
   (the study's policy trains on cached features). Reported per sample, since the batch sizes differ.
2. Evaluation. Env-steps per second of the baseline's rollouts (``afa.evaluation.baselines.BaselineActor`` in
   the lockstep loop) against PVR+AFA on EfficientNet-Lite0 (real weights, one batched PVR forward per step),
   the same scenes, rollouts and step budget; policies untrained, so every rollout runs to ``--max-steps``.

Usage: MUJOCO_GL=egl python bench/bench_baselines.py [--baseline act] [--size 64] [--steps 6] [--batch 8]
       [--rollouts 1] [--max-steps 30] [--threads 1]
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
import warnings
from pathlib import Path

import torch

from afa.baselines import load_baseline, train_baseline
from afa.core.config import EvalConfig
from afa.evaluation.baselines import BaselineActor
from afa.evaluation.lockstep import run_actor_rollouts, run_rollouts
from afa.policy.model import Policy
from afa.policy.pooling import create_pooling
from afa.policy.train import TrainConfig, TrainData, fit
from afa.pvr import create_pvr
from afa.robots.export import export_demos
from afa.sim.demos import DemoConfig, generate_demos
from afa.sim.metaworld import EnvConfig

TASK = "button-press-wall-v3"
SMALL_ACT = {"chunk_size": 20, "n_action_steps": 20}


def lerobot_step_seconds(log_text: str) -> float:
    """Mean of LeRobot's own per-step time (update + data) over the logged steps after the first."""
    rows = [(float(u), float(d)) for u, d in re.findall(r"updt_s:([\d.]+) data_s:([\d.]+)", log_text)][1:]
    if not rows:
        raise RuntimeError("no timed steps in lerobot-train's log: raise --steps")
    return sum(u + d for u, d in rows) / len(rows)


def afa_step_seconds(steps: int, batch: int, threads: int) -> float:
    """Seconds per step of the study's trainer: PVR+AFA on 1280 x 7 x 7 tokens (EfficientNet-Lite0)."""
    import numpy as np

    g = torch.Generator().manual_seed(0)
    n = 512
    data = TrainData(global_feat=torch.randn(n, 1280, generator=g), tokens=torch.randn(n, 49, 1280, generator=g).half(),
                     proprio=torch.randn(n, 4, generator=g), actions=torch.rand(n, 4, generator=g) * 2 - 1,
                     episode=np.arange(n) // 100, grid=(7, 7), num_tokens=49)  # fmt: skip
    torch.set_num_threads(threads)
    cfg = TrainConfig(steps=steps, batch_size=batch, warmup_steps=1, eval_every=steps, device="cpu")
    t0 = time.perf_counter()
    fit(data, "afa", [0], cfg, progress=False)
    return (time.perf_counter() - t0) / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--baseline", default="act")
    p.add_argument("--size", type=int, default=64)
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--rollouts", type=int, default=1, help="rollouts per domain (id, lighting, texture)")
    p.add_argument("--max-steps", type=int, default=30)
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()
    warnings.filterwarnings("ignore")
    torch.set_num_threads(a.threads)
    env_cfg = EnvConfig(TASK, image_size=a.size, shadows=False)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        generate_demos(DemoConfig(n_episodes=2, max_steps=120, max_tries_factor=4), env_cfg, tmp / "d.h5",
                       progress=False)  # fmt: skip
        export_demos(tmp / "d.h5", tmp / TASK, progress=False)
        with open(tmp / "train.log", "w") as log:
            meta = train_baseline(tmp / TASK, a.baseline, tmp / "ckpt", steps=a.steps, batch_size=a.batch, seed=0,
                                  task=TASK, policy_args=SMALL_ACT if a.baseline == "act" else {},
                                  threads=a.threads, log_file=log)  # fmt: skip
        lr_step = lerobot_step_seconds((tmp / "train.log").read_text())
        ours = afa_step_seconds(max(a.steps, 5), 128, a.threads)
        print(f"# {a.baseline}, {TASK}, {a.size}px, torch threads {a.threads}; lerobot-train {a.steps} steps at batch "
              f"{a.batch} took {meta['train_seconds']} s in all (start-up included)")  # fmt: skip
        print(f"train  {a.baseline}: {lr_step:.3f} s/step at batch {a.batch} = {a.batch / lr_step:.1f} samples/s")
        print(f"train  PVR+AFA (Lite0 tokens, cached): {ours:.3f} s/step at batch 128 = {128 / ours:.1f} samples/s")
        print(f"ratio  samples/s {a.baseline} / PVR+AFA: {(a.batch / lr_step) / (128 / ours):.3f}")

        cfg = EvalConfig(n_rollouts=a.rollouts, max_steps=a.max_steps, n_envs=3, device="cpu")
        policy, pre, post, _ = load_baseline(tmp / "ckpt")
        t0 = time.perf_counter()
        res = run_actor_rollouts(BaselineActor(policy, pre, post, 0, TASK), a.baseline, env_cfg, cfg, 0, progress=False)
        base = sum(r.steps for r in res) / (time.perf_counter() - t0)
        pvr = create_pvr("efficientnet_lite0")
        torch.manual_seed(0)
        afa = Policy(create_pooling("afa", pvr.embed_dim, pvr.grid)).eval()
        t0 = time.perf_counter()
        res = run_rollouts(afa, pvr, env_cfg, cfg, seed=0, progress=False)
        ours_eval = sum(r.steps for r in res) / (time.perf_counter() - t0)
        print(f"eval   {a.baseline}: {base:.2f} env-steps/s; PVR+AFA (Lite0): {ours_eval:.2f} env-steps/s; "
              f"ratio {base / ours_eval:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
