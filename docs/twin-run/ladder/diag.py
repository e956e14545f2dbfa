"""Train the privileged policy (seed S, STEPS), roll out on the 60 held-out layouts, trace failures against the
expert on the same layout. usage: diag.py STEPS SEED [NDEMO] [hidden] -> prints summary, saves policy."""
import json, sys, time
import numpy as np, torch, yaml
from afa.core.config import TrainConfig
from afa.sim.so101 import DEMO_SEED, TwinSim, sample_layout, WORLD
from afa.sim.tabletop import run_expert
import afa.robots.twin_state as TS
from afa.robots.twin_state import replay_expert, train_state_policy, box_pose
import os
if os.environ.get("ARMFRAME"):
    def _arm(box):
        box = np.asarray(box, np.float64).reshape(-1, 4); r = np.hypot(box[:, 0], box[:, 1]); b = np.arctan2(box[:, 1], box[:, 0]); rel = box[:, 3] - b
        return np.column_stack([r, b, box[:, 2], np.sin(4 * rel), np.cos(4 * rel)]).astype(np.float32)
    TS.privileged_input = _arm
privileged_input = lambda b: TS.privileged_input(b)
torch.set_num_threads(1)
steps, seed = int(sys.argv[1]), int(sys.argv[2])
ndemo = int(sys.argv[3]) if len(sys.argv) > 3 else 60
cfg = yaml.safe_load(open("config/so101-twin.yaml"))["train"]
cfg.update(steps=steps, device="cpu")
if len(sys.argv) > 4: cfg["hidden"] = [int(x) for x in sys.argv[4].split(",")]
t0 = time.process_time(); sim = TwinSim()
tl = [sample_layout("id", DEMO_SEED, e) for e in range(ndemo)]
rep = replay_expert(tl, 80, sim)
res = train_state_policy(rep, "privileged", TrainConfig(**cfg), seed=seed)
pol = res.policy; torch.save(pol, f"/tmp/twinrun/probe/pol_{steps}_{seed}_{ndemo}{os.environ.get("ARMFRAME", "")}.pt")
low, high = rep.action.min(0), rep.action.max(0)
def roll(lay):
    sim.reset(lay); tr = []
    for _ in range(60):
        g = privileged_input(box_pose(sim)); j = sim.joints.copy()
        a = pol.act(None, torch.from_numpy(g), torch.tensor(j[None], dtype=torch.float32), deterministic=True)[0].numpy().astype(np.float64)
        a = np.clip(a, low, high); tr.append((j, a, box_pose(sim)))
        sim.step(a)
    return sim.score(), tr
tra = np.array([[np.rad2deg(l.box_angle), np.rad2deg(l.box_yaw - l.box_angle)] for l in tl])
lays = [sample_layout("id", s, r) for s in range(3) for r in range(20)]
out = []
for k, lay in enumerate(lays):
    sc, tr = roll(lay)
    ang, yr = np.rad2deg(lay.box_angle), np.rad2deg(lay.box_yaw - lay.box_angle)
    near = np.sqrt(((tra - [ang, yr]) ** 2).sum(1)).min()
    out.append(dict(k=k, score=sc, ang=round(ang, 1), yawrel=round(yr, 1), near=round(near, 1)))
    if sc < 1:
        ex = []
        run_expert(WORLD, sim, lay, 80, lambda s, a, e: ex.append((s.joints.copy(), a.copy(), box_pose(s), e.phase.value)))
        print(f"FAIL k={k} score={sc} angle={ang:.1f} yawrel={yr:.1f} nearest-train={near:.1f}")
        for t in range(0, 60, 2):
            j, a, b = tr[t]
            line = f"  t={t:2d} pol grip {j[5]:5.1f}->{a[5]:5.1f} box z {1000*b[2]:5.1f} xy {1000*b[0]:6.1f},{1000*b[1]:6.1f}"
            if t < len(ex):
                ej, ea, eb, ph = ex[t]
                line += f" | exp {ph:8s} grip {ej[5]:5.1f}->{ea[5]:5.1f} box z {1000*eb[2]:5.1f} |dq| {np.abs(j[:5]-ej[:5]).max():5.1f}"
            print(line)
sc = np.array([o["score"] for o in out])
print("SUMMARY", json.dumps(dict(steps=steps, seed=seed, ndemo=ndemo, placed=int((sc == 1).sum()), n=len(sc), mean=float(sc.mean()),
      cpu_s=round(time.process_time() - t0), loss=res.curve[-1]["train_loss"])))
print("FAILED", [o for o in out if o["score"] < 1])
print("nearest-train median all", np.median([o["near"] for o in out]))
