"""The SO-101 twin's control step against its floor: bare ``mj_step`` x 50 (one 0.1 s control period) plus
rendering the two cameras; and the expert's IK, the masks, and the original (undecimated) meshes.

    MUJOCO_GL=egl .venv/bin/python bench/bench_twin.py [--size 224] [--steps 40]

Prints ms per control step and the ratios; one process, alternating measurements, so the ratios hold on a
shared machine (the absolute numbers do not).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def _best(fn, reps: int = 3) -> float:
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def main() -> None:
    import mujoco

    from afa.sim.so101 import TwinSim, sample_layout
    from afa.sim.so101.expert import Expert

    p = argparse.ArgumentParser()
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--steps", type=int, default=40)
    a = p.parse_args()
    sim = TwinSim(a.size, a.size)
    full = TwinSim(a.size, a.size, decimated=False)
    lay = sample_layout("ood", 0, 0)
    n = a.steps

    def physics():
        sim.reset(lay)
        for _ in range(n * sim.n_substeps):
            mujoco.mj_step(sim.model, sim.data)

    def render(s):
        def f():
            for _ in range(n):
                s.render("top")
                s.render("wrist")
        return f

    def masks():
        for _ in range(n):
            sim.masks("top")

    def twin_steps():  # what a closed-loop step costs the twin: step + both cameras + joints
        sim.reset(lay)
        hold = sim.joints
        for _ in range(n):
            sim.step(hold)
            sim.render("top")
            sim.render("wrist")
            _ = sim.joints

    def expert():
        sim.reset(lay)
        e = Expert(sim)
        for _ in range(n):
            sim.step(e.act())

    sim.reset(lay)
    full.reset(lay)
    render(sim)()  # warm-up
    render(full)()
    t = {"physics": _best(physics), "render": _best(render(sim)), "render_full": _best(render(full)),
         "masks": _best(masks), "twin": _best(twin_steps), "expert": _best(expert)}
    ms = {k: 1e3 * v / n for k, v in t.items()}
    floor = ms["physics"] + ms["render"]
    print(f"{a.size} x {a.size}, {n} control steps (50 x mj_step each), ms per control step:")
    print(f"  floor: mj_step x 50 = {ms['physics']:.1f} + render top + wrist = {ms['render']:.1f} -> {floor:.1f}")
    print(f"  twin step (step + two cameras + joints): {ms['twin']:.1f} = {ms['twin'] / floor:.2f} x floor "
          f"({1e3 / ms['twin']:.1f} steps/s)")
    print(f"  expert step (IK + step, no render): {ms['expert']:.1f} ({ms['expert'] / ms['physics']:.2f} x physics)")
    print(f"  top-camera mask: {ms['masks']:.1f}")
    print(f"  two cameras, original meshes: {ms['render_full']:.1f} = {ms['render_full'] / ms['render']:.2f} x "
          "the decimated")
    print(f"  bare mj_step: {1e3 * t['physics'] / (n * sim.n_substeps):.3f} ms "
          f"({np.round(n * sim.n_substeps / t['physics'])} steps/s)")


if __name__ == "__main__":
    main()
