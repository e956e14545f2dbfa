"""The ladder's privileged / proprio rung on its own (no images): train on the expert's replay of the 60
training layouts (DEMO_SEED, 0..59), roll out on held-out layouts (seeds 0..2, rollouts 0..19).
usage: priv.py KIND STEPS [hidden] -> json"""
import json, sys, time
import numpy as np, torch, yaml
from afa.core.config import TrainConfig
from afa.sim.so101 import DEMO_SEED, TwinSim, sample_layout
from afa.robots.twin_state import replay_expert, train_state_policy, rollout_state_policy
torch.set_num_threads(1)
kind, steps = sys.argv[1], int(sys.argv[2])
cfg = yaml.safe_load(open("config/so101-twin.yaml"))["train"]
cfg.update(steps=steps, device="cpu")
if len(sys.argv) > 3: cfg["hidden"] = [int(x) for x in sys.argv[3].split(",")]
t0 = time.process_time(); sim = TwinSim()
rep = replay_expert([sample_layout("id", DEMO_SEED, e) for e in range(60)], 80, sim)
res = train_state_policy(rep, kind, TrainConfig(**cfg))
low, high = rep.action.min(0), rep.action.max(0)
lays = [sample_layout("id", s, r) for s in range(3) for r in range(20)]
outs = rollout_state_policy(res.policy, kind, lays, 60, sim, low, high)
tr = rollout_state_policy(res.policy, kind, [sample_layout("id", DEMO_SEED, e) for e in range(10)], 60, sim, low, high)
sc = [o["score"] for o in outs]
print(json.dumps({"kind": kind, "steps": steps, "expert_train": float(np.mean(rep.scores)), "placed": int(sum(s == 1 for s in sc)),
  "n": len(sc), "mean": float(np.mean(sc)), "scores": sc, "train_placed": sum(o["score"] == 1 for o in tr),
  "final_loss": res.curve[-1] if res.curve else None, "cpu_s": round(time.process_time() - t0)}))
