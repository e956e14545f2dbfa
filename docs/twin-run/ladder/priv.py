"""Prototype: privileged (box pose) and proprio-only policies, trained on 60 expert demos, closed loop."""
import sys, time, json
import numpy as np, torch
from afa.sim.so101 import TwinSim, sample_layout, DEMO_SEED
from afa.sim.so101.expert import Expert
from afa.sim.so101.record import SETTLE_STEPS
from afa.policy.train import TrainData, fit
from afa.core.config import TrainConfig

def box_pose(sim):
    q = sim.data.qpos[sim.box_qadr:sim.box_qadr+7]
    w, x, y, z = q[3:7]
    yaw = np.arctan2(2*(w*z+x*y), 1-2*(y*y+z*z))
    return np.array([q[0], q[1], q[2], np.sin(4*yaw), np.cos(4*yaw)])

def demos(sim, n, seed=DEMO_SEED, max_steps=80):
    S, A, B, E, T = [], [], [], [], []
    for e in range(n):
        sim.reset(sample_layout("id", seed, e)); ex = Expert(sim); settle = 0
        for t in range(max_steps):
            a = ex.act()
            S.append(sim.joints.copy()); A.append(a); B.append(box_pose(sim)); E.append(e); T.append(t)
            sim.step(a); settle += ex.done
            if settle >= SETTLE_STEPS: break
        assert sim.score() == 1.0, (e, sim.score())
    f = lambda x: torch.tensor(np.asarray(x), dtype=torch.float32)
    return f(S), f(A), f(B), np.asarray(E), np.asarray(T)

def rollout(sim, pol, layout, kind, max_steps=60):
    sim.reset(layout)
    for t in range(max_steps):
        p = torch.tensor(sim.joints, dtype=torch.float32)[None]
        g = torch.tensor(box_pose(sim), dtype=torch.float32)[None] if kind == "priv" else torch.zeros(1, 5)
        a = pol.act(None, g, p, deterministic=True)[0].numpy().astype(np.float64)
        sim.step(a)
    return sim.score()

if __name__ == "__main__":
    kind = sys.argv[1]; steps = int(sys.argv[2]); hidden = [int(h) for h in sys.argv[3].split(",")]
    sim = TwinSim(); t0 = time.time()
    S, A, B, E, T = demos(sim, 60)
    print("frames", len(S), "demo s", round(time.time()-t0, 1), flush=True)
    g = B if kind == "priv" else torch.zeros_like(B)
    data = TrainData(global_feat=g, tokens=None, proprio=S, actions=A, episode=E)
    cfg = TrainConfig(steps=steps, batch_size=64, lr=3e-4, warmup_steps=200, hidden=tuple(hidden), device="cpu", eval_every=max(steps//5,1))
    res = fit(data, "global", [0], cfg, action_norm="minmax", progress=False)
    pol = res[0].policy
    print("curve", [round(r["train_loss"], 5) for r in res[0].curve], flush=True)
    tr = [rollout(sim, pol, sample_layout("id", DEMO_SEED, e), kind) for e in range(10)]
    ho = [rollout(sim, pol, sample_layout("id", 0, r), kind) for r in range(20)]
    print(json.dumps({"kind": kind, "steps": steps, "hidden": hidden, "train_layouts": tr, "heldout": ho,
                      "train_mean": float(np.mean(tr)), "heldout_mean": float(np.mean(ho)), "s": round(time.time()-t0,1)}))
