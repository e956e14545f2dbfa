import sys, json, time, torch
from afa.policy.train import load_training_data, fit
from afa.core.config import TrainConfig
torch.set_num_threads(1)
pool, norm, steps = sys.argv[1], sys.argv[2] == "z", int(sys.argv[3])
R = "/work/main/results"
need = pool != "global"
d = load_training_data(f"{R}/features/efficientnet_lite0/so101_twin.h5", f"{R}/demos/so101_twin.h5", need_tokens=need)
v = load_training_data(f"{R}/features/efficientnet_lite0/so101_twin-test.h5", f"{R}/demos/so101_twin-test.h5", need_tokens=need)
cfg = TrainConfig(steps=steps, batch_size=64, lr=3e-4, warmup_steps=200, hidden=(256,256,256), device="cpu", eval_every=250, feature_norm=norm)
t = time.time(); c = fit(d, pool, [0], cfg, action_norm="minmax", val_data=v, progress=False)[0].curve
best = min(c, key=lambda r: r["val_loss"])
print(json.dumps({"pooling": pool, "feature_norm": norm, "steps": steps, "final_train": c[-1]["train_loss"], "final_val": c[-1]["val_loss"], "best_val": best["val_loss"], "best_step": best["step"], "val_curve": [round(r["val_loss"], 4) for r in c], "s": round(time.time()-t)}))
