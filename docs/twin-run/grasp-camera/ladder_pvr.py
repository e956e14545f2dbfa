"""The ladder's rungs (afa.robots.twin_diagnostics, the same rung functions run_ladder calls) on the PVR column
only: the AFA policies were not trained in this session; no grasp tolerance rung (measured at 5c4ff23, n = 40
per cell, docs/twin.md); rung 2's held-out row is the table's (its rollouts were still running)."""
import json, time
from pathlib import Path
import numpy as np, pandas as pd, yaml
from afa.core.config import TrainConfig
from afa.core.utils import set_threads, setup_logging
from afa.sim import ensure_gl_backend, preload_torchvision
setup_logging("logs/ladder_pvr.log"); set_threads(1); preload_torchvision(); ensure_gl_backend()
import afa.robots.twin_diagnostics as D
from afa.io import demos as demos_file, features as features_file
from afa.sim.so101 import TwinSim, sample_layout
cfg = yaml.safe_load(open("config/so101-twin.yaml")); t = cfg["twin"]
pols = {"global": [f"results/policies/efficientnet_lite0/global/so101_twin/seed{s}/policy.pt" for s in cfg["seeds"]]}
t0 = time.perf_counter(); root, rows = Path("results/twin/so101_twin"), D._Rows()
demos = demos_file.read_demos("results/demos/so101_twin.h5", ("proprio", "actions", "episode", "step", "images"))
test = demos_file.read_demos("results/demos/so101_twin-test.h5", ("proprio", "actions", "episode", "step"))
lerobot = json.loads(demos["attrs"]["lerobot"])
train_eps = [int(e) for e in lerobot["episodes"]]
test_eps = [int(e) for e in json.loads(test["attrs"]["lerobot"])["episodes"]]
sim = TwinSim(224, 224)
train_layouts, test_layouts = D._layouts(root, train_eps), D._layouts(root, test_eps)
rep = D.replay_expert(train_layouts, t["demo_max_steps"], sim); gap = D._check_replay(rep, demos, "training demonstrations")
rep_test = D.replay_expert(test_layouts, t["demo_max_steps"], sim); D._check_replay(rep_test, test, "held-out demonstrations")
heldout = [sample_layout("id", s, r) for s in cfg["seeds"] for r in range(t["rollouts"])]
state_curves = D._rung_state(rows, rep, rep_test, train_layouts, heldout, TrainConfig(**cfg["train"]), t["max_steps"], 10, sim)
curves = D._rung_curves(rows, pols)
feats = features_file.load_features("results/features/efficientnet_lite0/so101_twin.h5", tokens=True, attention=False)
tfeats = features_file.load_features("results/features/efficientnet_lite0/so101_twin-test.h5", tokens=True, attention=False)
step_err, pooled = D._rung_errors(rows, pols, feats, tfeats, demos, test, lerobot["action_names"])
kept = json.loads((root / "afa_twin.json").read_text())["layout_rollouts"]
D._rung_closed_loop(rows, pols, kept, train_eps, pd.DataFrame({"pooling": [], "score": []}), t["max_steps"], 10,
                    "resources/weights", 224, 224)
rows[:] = [r for r in rows if r["n"] > 0]
vis = D._box_visible(root, train_eps, demos["episode"], demos["step"]) if (root / "afa_masks.h5").is_file() else None
D._rung_probe(rows, demos, train_layouts, feats, pooled, vis)
sim.close()
D._write(rows, "reports/twin_diagnostics.csv", "reports/twin_diagnostics.md", gap, time.perf_counter() - t0)
D._figure(curves, state_curves, step_err, "reports/twin_diagnostics.png")
print("cpu_s", time.process_time())
