import sys, time, json
import numpy as np, torch
sys.path.insert(0, "/work/main")
from afa.sim.so101 import TwinSim, sample_layout, DEMO_SEED
from afa.robots.twin_diagnostics import replay_expert, privileged_input, _box_pose
from afa.policy.train import TrainData, fit
from afa.core.config import TrainConfig
torch.set_num_threads(1)
std, steps = sys.argv[1] == "z", int(sys.argv[2])
sim = TwinSim(); t0 = time.time()
rep = replay_expert([sample_layout("id", DEMO_SEED, e) for e in range(60)], 80, sim)
G = privileged_input(rep.box); mu, sd = G.mean(0), G.std(0) + 1e-6
f = (lambda g: (g - mu) / sd) if std else (lambda g: g)
cfg = TrainConfig(steps=steps, batch_size=64, lr=3e-4, warmup_steps=200, hidden=(256,256,256), device="cpu", eval_every=1000)
res = fit(TrainData(global_feat=torch.from_numpy(f(G)), tokens=None, proprio=torch.from_numpy(rep.state.astype(np.float32)), actions=torch.from_numpy(rep.action.astype(np.float32)), episode=rep.episode), "global", [0], cfg, action_norm="minmax", progress=False)[0]
pol = res.policy; low, high = rep.action.min(0), rep.action.max(0)
def roll(lay):
    sim.reset(lay)
    for _ in range(60):
        a = pol.act(None, torch.from_numpy(f(privileged_input(_box_pose(sim)))), torch.tensor(sim.joints[None], dtype=torch.float32), deterministic=True)[0].numpy().astype(np.float64)
        sim.step(np.clip(a, low, high))
    return sim.score()
ho = [roll(sample_layout("id", 0, r)) for r in range(20)] + [roll(sample_layout("id", 1, r)) for r in range(20)]
print(json.dumps({"std": std, "steps": steps, "curve": [round(r["train_loss"], 5) for r in res.curve], "heldout": ho, "success": int(sum(np.asarray(ho) == 1)), "n": len(ho), "mean": float(np.mean(ho)), "s": round(time.time()-t0)}))
