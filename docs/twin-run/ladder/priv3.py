import sys, time, json, os
import numpy as np, torch
from afa.sim.so101 import TwinSim, sample_layout, DEMO_SEED
from afa.sim.so101.expert import Expert
from afa.sim.so101.record import SETTLE_STEPS
from afa.policy.train import TrainData, fit
from afa.policy.model import save_policy, load_policy
from afa.core.config import TrainConfig
sys.path.insert(0, "/tmp/ladder")
from priv import box_pose
torch.set_num_threads(1)
sim = TwinSim()
S, A, B, E, T, PH = [], [], [], [], [], []
for e in range(60):
    sim.reset(sample_layout("id", DEMO_SEED, e)); ex = Expert(sim); settle = 0
    for t in range(80):
        s = sim.joints.copy(); b = box_pose(sim); a = ex.act()
        S.append(s); A.append(a); B.append(b); E.append(e); T.append(t); PH.append(ex.phase.value + f":{ex.n}")
        sim.step(a); settle += ex.done
        if settle >= SETTLE_STEPS: break
f = lambda x: torch.tensor(np.asarray(x), dtype=torch.float32)
S, A, B = f(S), f(A), f(B)
path = "/tmp/ladder/pol_c.pt"
if not os.path.exists(path):
    cfg = TrainConfig(steps=20000, batch_size=64, lr=3e-4, warmup_steps=200, hidden=(256,256,256), device="cpu", eval_every=4000)
    pol = fit(TrainData(global_feat=B, tokens=None, proprio=S, actions=A, episode=np.asarray(E)), "global", [0], cfg, action_norm="minmax", progress=False)[0].policy
    save_policy(path, pol, {})
pol, _ = load_policy(path)
with torch.no_grad(): pred = pol.act(None, B, S, deterministic=True)
err = (pred - A).numpy()
ph = np.array([p.split(":")[0] for p in PH])
for p in dict.fromkeys(ph):
    m = ph == p
    print(f"{p:8s} n={m.sum():4d} rmse", np.sqrt((err[m]**2).mean(0)).round(2))
# hold phases: per counter
for p in ("close", "open"):
    for n in range(8):
        m = np.array(PH) == f"{p}:{n}"
        if m.sum(): print(p, n, m.sum(), "grip act", A[m,5].mean().item(), "grip state", S[m,5].mean().item(), "rmse", np.sqrt((err[m]**2).mean(0)).round(2))
