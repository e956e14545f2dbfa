import sys, time, json, os
import numpy as np, torch
from afa.sim.so101 import TwinSim, sample_layout, DEMO_SEED
from afa.policy.train import TrainData, fit
from afa.core.config import TrainConfig
sys.path.insert(0, "/tmp/ladder")
from priv import demos, rollout, box_pose

def cached(sim, name, seed, n):
    f = f"/tmp/ladder/{name}.pt"
    if os.path.exists(f): return torch.load(f, weights_only=False)
    d = demos(sim, n, seed); torch.save(d, f); return d

if __name__ == "__main__":
    kind, steps, hidden, norm = sys.argv[1], int(sys.argv[2]), [int(h) for h in sys.argv[3].split(",")], sys.argv[4]
    lr = float(sys.argv[5]) if len(sys.argv) > 5 else 3e-4
    torch.set_num_threads(1)
    sim = TwinSim(); t0 = time.time()
    S, A, B, E, T = cached(sim, "train60", DEMO_SEED, 60)
    vS, vA, vB, vE, vT = cached(sim, "val10", 0, 10)   # held-out demos on the evaluation layouts of seed 0 (0..9)
    g = B if kind == "priv" else torch.zeros_like(B)
    data = TrainData(global_feat=g, tokens=None, proprio=S, actions=A, episode=E)
    cfg = TrainConfig(steps=steps, batch_size=64, lr=lr, warmup_steps=200, hidden=tuple(hidden), device="cpu", eval_every=max(steps//5,1))
    pol = fit(data, "global", [0], cfg, action_norm=norm, progress=False)[0].policy
    with torch.no_grad():
        vg = vB if kind == "priv" else torch.zeros_like(vB)
        pred = pol.act(None, vg, vS, deterministic=True); tpred = pol.act(None, g, S, deterministic=True)
    rmse_v = ((pred - vA) ** 2).mean(0).sqrt().numpy().round(2).tolist()
    rmse_t = ((tpred - A) ** 2).mean(0).sqrt().numpy().round(2).tolist()
    tr = [rollout(sim, pol, sample_layout("id", DEMO_SEED, e), kind) for e in range(10)]
    ho = [rollout(sim, pol, sample_layout("id", 0, r), kind) for r in range(10, 30)]
    print(json.dumps({"kind": kind, "steps": steps, "hidden": hidden, "norm": norm, "lr": lr, "rmse_train_units": rmse_t, "rmse_val_units": rmse_v,
                      "train_layouts": tr, "heldout": ho,
                      "train_mean": float(np.mean(tr)), "heldout_mean": float(np.mean(ho)), "s": round(time.time()-t0,1)}))
