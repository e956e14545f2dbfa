import sys, time, json, os
import numpy as np, torch, mujoco
from afa.sim.so101 import TwinSim, sample_layout, DEMO_SEED
from afa.sim.so101.env import from_lerobot, HOME_DEG
from afa.sim.so101.expert import Expert
from afa.sim.so101.record import SETTLE_STEPS
from afa.policy.train import TrainData, fit
from afa.core.config import TrainConfig
sys.path.insert(0, "/tmp/ladder")
from priv import box_pose, rollout
torch.set_num_threads(1)
noise, jitter, tag = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
steps = int(sys.argv[4]) if len(sys.argv) > 4 else 20000
def demos(sim, n, seed):
    S, A, B, E = [], [], [], []; tries = 0; kept = 0
    while kept < n:
        rng = np.random.default_rng([seed, tries]); lay = sample_layout("id", seed, tries); tries += 1
        sim.reset(lay)
        if jitter > 0:
            h = np.asarray(HOME_DEG) + np.concatenate([rng.uniform(-jitter, jitter, 5), [0]])
            q = from_lerobot(sim.model, h); sim.data.qpos[sim.qadr] = q; sim.data.ctrl[sim.act_ids] = q; mujoco.mj_forward(sim.model, sim.data)
        ex = Expert(sim); settle = 0; ep = []
        for t in range(80):
            a = ex.act(); ep.append((sim.joints.copy(), a, box_pose(sim)))
            if noise > 0 and not ex.done: a = a + np.concatenate([rng.normal(0, noise, 5), [0]])
            sim.step(a); settle += ex.done
            if settle >= SETTLE_STEPS: break
        if sim.score() < 1: continue
        for s, a, b in ep: S.append(s); A.append(a); B.append(b); E.append(kept)
        kept += 1
    f = lambda x: torch.tensor(np.asarray(x), dtype=torch.float32)
    return f(S), f(A), f(B), np.asarray(E), tries
sim = TwinSim(); t0 = time.time()
S, A, B, E, tries = demos(sim, 60, DEMO_SEED)
cfg = TrainConfig(steps=steps, batch_size=64, lr=3e-4, warmup_steps=200, hidden=(256,256,256), device="cpu", eval_every=4000)
pol = fit(TrainData(global_feat=B, tokens=None, proprio=S, actions=A, episode=E), "global", [0], cfg, action_norm="minmax", progress=False)[0].policy
tr = [rollout(sim, pol, sample_layout("id", DEMO_SEED, e), "priv") for e in range(10)]
ho = [rollout(sim, pol, sample_layout("id", 0, r), "priv") for r in range(10, 30)]
print(json.dumps({"noise": noise, "jitter": jitter, "steps": steps, "tries": tries, "frames": len(S), "train_layouts": tr, "heldout": ho,
  "train_mean": float(np.mean(tr)), "heldout_mean": float(np.mean(ho)), "heldout_success": int(sum(np.asarray(ho) == 1)), "s": round(time.time()-t0, 1)}))
