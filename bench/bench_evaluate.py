"""Closed-loop evaluation speed: N environments in lockstep with one batched PVR forward per step, against
the one-env, one-forward-per-step loop that peer code bases use, and where the time goes.

Measured in one process, one after the other, on the same rollouts (domains x rollouts, max_steps each):
  reference    one env, rollouts one after another; each step: render -> encode(1 image) -> policy.act
               -> step (PVM-Robotics / CortexBench style)
  batched      afa.evaluation.evaluate.run_rollouts with --n-envs environments in lockstep
  breakdown    seconds per component of the batched run (reset, env step = physics + render, PVR, policy);
               the env step is split into physics and render with separate per-call timings
  floor        per env-step: a bare physics step + one bare render (of that rollout's domain) + the bare PVR
               forward of one image (on the CPU the loop encodes each environment's frame alone; on a GPU 1/n_envs
               of one batched forward of n_envs images); printed as floor / batched (the goal: >= 0.9)
  projection   the paper grid's cost (config/paper.yaml) from the measured per-step costs

Policies have random weights (nothing is trained): the rollouts run to max_steps, an upper bound of the
real cost (trained policies stop at success).

Usage: MUJOCO_GL=egl python bench/bench_evaluate.py [--pvr random_vit_t16] [--pooling afa] [--size 224]
       [--shadows 1] [--n-envs 4] [--rollouts 2] [--max-steps 40] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np
import torch

from afa.core.config import EvalConfig
from afa.core.utils import stable_hash
from afa.evaluation.lockstep import run_rollouts
from afa.policy.model import Policy
from afa.policy.pooling import create_pooling
from afa.pvr import create_pvr
from afa.sim.metaworld import EnvConfig, VisuomotorEnv
from afa.sim.metaworld.perturb import sample_scene


def reference_loop(policy, pvr, env_cfg, cfg: EvalConfig, seed: int) -> tuple[int, float]:
    """One env, one rollout at a time, one PVR forward per step. Returns (env-steps, seconds)."""
    steps = 0
    t0 = time.perf_counter()
    with VisuomotorEnv(env_cfg) as env, torch.inference_mode():
        for domain in cfg.domains:
            for i in range(cfg.n_rollouts):
                env.apply_scene(sample_scene(domain, env_cfg.task, seed, i))
                obs = env.reset("eval", i)
                g = torch.Generator().manual_seed(stable_hash("ref", seed, domain, i))
                for _ in range(cfg.max_steps):
                    out = pvr.encode(torch.from_numpy(obs.image.copy())[None])
                    action = policy.act(out.tokens.half().float(), out.global_feat,
                                        torch.from_numpy(obs.proprio)[None], generator=g)  # fmt: skip
                    obs, success = env.step(action[0].numpy())
                    steps += 1
                    if success:
                        break
    return steps, time.perf_counter() - t0


def per_call(fn, n: int) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def physics_and_render(env_cfg, n: int = 30) -> dict[str, float]:
    """Per-call seconds of a MetaWorld step without rendering, and of one render, per domain."""
    out = {}
    with VisuomotorEnv(env_cfg) as env:
        env.reset("eval", 0)
        zero = np.zeros(4, np.float32)
        out["physics"] = per_call(lambda: env._env.step(zero), n)  # MetaWorld step only, no image
        for domain in ("id", "lighting", "texture"):
            env.apply_scene(sample_scene(domain, env_cfg.task, 0, 0))
            out[f"render_{domain}"] = per_call(env.render, n)
        env.restore_scene()
    return out


def batched_forward(pvr, n: int, size: int, device: str, reps: int = 5) -> float:
    """Seconds of one bare PVR forward of ``n`` images (what one lockstep step costs at best)."""
    images = torch.from_numpy(np.random.default_rng(0).integers(0, 256, (n, size, size, 3), dtype=np.uint8)).to(device)
    with torch.inference_mode():
        return per_call(lambda: pvr.encode(images), reps)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="button-press-wall-v3")
    p.add_argument("--pvr", default="random_vit_t16")
    p.add_argument("--pooling", default="afa")
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--shadows", type=int, default=1)
    p.add_argument("--n-envs", type=int, default=4)
    p.add_argument("--rollouts", type=int, default=2, help="rollouts per domain")
    p.add_argument("--max-steps", type=int, default=40)
    p.add_argument("--threads", type=int, default=1, help="torch threads (Snakemake gives an eval job 1)")
    p.add_argument("--skip-reference", action="store_true")
    p.add_argument("--device", default="cpu", help="PVR and policy device (cpu, cuda, cuda:N)")
    a = p.parse_args()
    warnings.filterwarnings("ignore")
    torch.set_num_threads(a.threads)

    t0 = time.perf_counter()
    pvr = create_pvr(a.pvr, device=a.device)
    t_pvr_create = time.perf_counter() - t0
    torch.manual_seed(0)
    policy = Policy(create_pooling(a.pooling, pvr.embed_dim, pvr.grid)).eval().to(a.device)
    env_cfg = EnvConfig(a.task, image_size=a.size, shadows=bool(a.shadows))
    cfg = EvalConfig(n_rollouts=a.rollouts, max_steps=a.max_steps, n_envs=a.n_envs, device=a.device)
    print(f"# {a.pvr} + {a.pooling}, {a.task}, {a.size}px, shadows={bool(a.shadows)}, torch threads={a.threads}, "
          f"{len(cfg.domains)} domains x {a.rollouts} rollouts x {a.max_steps} steps; PVR built in {t_pvr_create:.1f} s")  # fmt: skip

    res = {}
    if not a.skip_reference:
        n, dt = reference_loop(policy, pvr, env_cfg, cfg, seed=0)
        res["reference"] = n / dt
        print(f"reference (1 env, 1 forward/step): {n} steps in {dt:.1f} s = {n / dt:.2f} env-steps/s")

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    results = run_rollouts(policy, pvr, env_cfg, cfg, seed=0, progress=False, timings=timings)
    dt = time.perf_counter() - t0
    n = sum(r.steps for r in results)
    res["batched"] = n / dt
    print(f"batched ({a.n_envs} envs, 1 forward/step):  {n} steps in {dt:.1f} s = {n / dt:.2f} env-steps/s")
    if "reference" in res:
        print(f"speed-up batched / reference: {res['batched'] / res['reference']:.2f}x")

    pr = physics_and_render(env_cfg)
    n_per_domain = {d: sum(r.steps for r in results if r.domain == d) for d in cfg.domains}
    render = sum(pr[f"render_{d}"] * n_per_domain[d] for d in cfg.domains)
    physics = pr["physics"] * n
    other_env = max(timings["env_step"] - render - physics, 0.0)
    rows = {
        "render (in env step)": render,
        "physics (in env step)": physics,
        "env step, rest (obs, clipping)": other_env,
        "PVR forward (batched)": timings["pvr"],
        "policy forward": timings["policy"],
        "action sampling": timings["sample"],
        "reset + scene + first frame": timings["reset"],
    }
    # the forward the loop runs: one per environment on the CPU (afa.evaluation.lockstep._actions), batched on a GPU
    batch = 1 if a.device == "cpu" else min(cfg.n_envs, len(cfg.domains) * cfg.n_rollouts)
    fwd = batched_forward(pvr, batch, a.size, a.device)
    floor = physics + render + fwd * n / batch
    res["floor"] = n / floor
    print(f"floor (bare physics + render + bare forwards of {batch} image(s), 1 image per env-step): "
          f"{n / floor:.2f} env-steps/s; batched / floor = **{floor / dt:.2f}** (one bare forward {1e3 * fwd:.1f} ms)")
    rest = dt - sum(rows.values())
    rows["loop overhead"] = max(rest, 0.0)
    print("\nwhere the time goes (batched run):")
    print("| component | s | ms / env-step | share |\n|---|---|---|---|")
    for k, v in rows.items():
        print(f"| {k} | {v:.2f} | {1e3 * v / n:.1f} | {100 * v / dt:.0f}% |")
    print("per call: physics {:.2f} ms, render id {:.1f} ms, lighting {:.1f} ms, texture {:.1f} ms".format(
        1e3 * pr["physics"], 1e3 * pr["render_id"], 1e3 * pr["render_lighting"], 1e3 * pr["render_texture"]))  # fmt: skip

    # Paper grid: 15 PVRs x 4 poolings x 10 tasks x 5 seeds, 3 domains x 25 rollouts x <= 175 steps.
    policies = 15 * 4 * 10 * 5  # evaluated in 15 * 4 * 10 jobs (one per PVR, pooling, task)
    steps = policies * 3 * 25 * 175
    env_s = (render + physics + other_env) / n  # CPU seconds per env-step outside the PVR
    pvr_s = timings["pvr"] / n
    print(f"\nprojection, paper grid: {policies} policies, <= {steps / 1e6:.1f} M env-steps")
    print(f"  simulator + render at the measured {1e3 * env_s:.1f} ms/step: {steps * env_s / 3600:.0f} core-hours "
          "(CPU-bound, llvmpipe; a GPU EGL renderer would cut this, not measured here)")  # fmt: skip
    print(f"  {a.pvr} forward at the measured {1e3 * pvr_s:.1f} ms/step on this CPU: {steps * pvr_s / 3600:.0f} core-hours; "
          "on one GPU the ViT-B forward at batch 25 is not measured here (no GPU in this run)")  # fmt: skip
    print(json.dumps({"env_steps_per_s": res, "seconds": {k: round(v, 3) for k, v in rows.items()}}))


if __name__ == "__main__":
    main()
