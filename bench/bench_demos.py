"""Demo-generation speed against the bare render-plus-step floor, and per-frame rendering costs.

Measured in one process, one after the other:
  floor        MetaWorld step + one render of the image (no expert, no mask, no HDF5)
  demos        afa.sim.demos.generate_demos (expert, image + mask from one scene update, gzip HDF5)
  render       per-frame cost of an in-domain, a lighting and a texture frame (scenes applied once)
  switch       cost of applying a scene (lighting: model arrays + kinematics; texture: tex_data + upload)
  quality      render cost with shadows (and reflections) on vs off, and of the mask render

Usage: MUJOCO_GL=egl python bench/bench_demos.py [--task button-press-wall-v3] [--size 224] [--steps 70]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from afa.sim.demos import DemoConfig, generate_demos
from afa.sim.metaworld import EnvConfig, VisuomotorEnv
from afa.sim.metaworld.perturb import sample_scene


def per_call(fn, n: int) -> float:
    fn()  # warm-up
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="button-press-wall-v3")
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--steps", type=int, default=70, help="demo length (the expert needs ~60 on the default)")
    p.add_argument("--frames", type=int, default=20, help="frames per render measurement")
    p.add_argument("--no-shadows", action="store_true")
    args = p.parse_args()
    warnings.filterwarnings("ignore", message="Constant")
    cfg = EnvConfig(args.task, image_size=args.size, shadows=not args.no_shadows)
    rows: list[tuple[str, float, str]] = []

    with VisuomotorEnv(cfg) as env:
        env.reset("train", 0)
        zero = np.zeros(4, np.float32)

        def floor_frame():
            env._env.step(zero)
            env.render()

        floor = per_call(floor_frame, args.steps)
        rows.append(("floor: step + render", floor, f"{1 / floor:.1f} frames/s"))

    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        stats = generate_demos(DemoConfig(1, args.steps, 1), cfg, Path(d) / "demos.h5", progress=False)
        demo = (time.perf_counter() - t) / (stats["n_tries"] * args.steps)
    rows.append(
        (
            "demos: full pipeline",
            demo,
            f"{1 / demo:.1f} frames/s = {floor / demo:.2f} x floor (includes env creation, resets)",
        )
    )

    with VisuomotorEnv(cfg) as env:
        env.reset("eval", 0)
        r_id = per_call(env.render, args.frames)
        rows.append(("render in-domain", r_id, "1.00 x"))
        for domain in ("lighting", "texture"):
            scene = sample_scene(domain, cfg.task, 0, 0)
            env.apply_scene(scene)
            r = per_call(env.render, args.frames)
            rows.append((f"render {domain}", r, f"{r / r_id:.2f} x in-domain"))
            env.restore_scene()
            switch = per_call(lambda s=scene: env.apply_scene(s), 5)
            env.restore_scene()
            rows.append((f"apply {domain} scene", switch, "once per rollout"))
        r_mask = per_call(env.render_with_mask, args.frames)
        rows.append(("render image + mask", r_mask, f"{r_mask / r_id:.2f} x image only"))
        env.set_shadows(not cfg.shadows)
        r_other = per_call(env.render, args.frames)
        env.set_shadows(cfg.shadows)
        on, off = (r_id, r_other) if cfg.shadows else (r_other, r_id)
        rows.append(("render shadows on", on, f"{on / off:.2f} x off"))
        rows.append(("render shadows off", off, "1.00 x"))

    print(
        f"\n{args.task}, {args.size}x{args.size}, camera {cfg.camera}, shadows {cfg.shadows}, "
        f"expert {stats['n_episodes']}/{stats['n_tries']} tries"
    )
    print(f"{'measure':<24} {'ms/frame':>9}  note")
    for name, sec, note in rows:
        print(f"{name:<24} {sec * 1e3:9.1f}  {note}")


if __name__ == "__main__":
    main()
