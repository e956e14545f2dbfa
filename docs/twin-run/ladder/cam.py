"""Step-0 probe: box (x, y) from the EfficientNet-Lite0 global feature / 7x7 channel-mean map, 60 layouts, LOO ridge."""
import sys, json
import numpy as np, torch
import afa.sim.so101.env as envmod
from afa.sim.so101 import TwinSim, sample_layout, DEMO_SEED
from afa.pvr import create_pvr
home = tuple(float(v) for v in sys.argv[1].split(",")) if len(sys.argv) > 1 and sys.argv[1] != "-" else None
cam = [float(v) for v in sys.argv[2].split(",")] if len(sys.argv) > 2 and sys.argv[2] != "-" else None
if home: envmod.HOME_DEG = home
import afa.sim.so101.scene as sc
if cam:
    orig = sc._add_cameras
    def patched(spec, world):
        orig(spec, world)
        c = world.first_camera() if False else None
    # edit camera after build
sim = TwinSim()
if cam:
    cid = sim.model.camera("top").id
    sim.model.cam_pos[cid] = cam[:3]; sim.model.cam_fovy[cid] = cam[3]
pvr = create_pvr("efficientnet_lite0")
imgs, xy, pix = [], [], []
for e in range(60):
    lay = sample_layout("id", DEMO_SEED, e); sim.reset(lay)
    imgs.append(sim.render("top")); xy.append([*lay.box_xy, np.rad2deg(lay.box_yaw - lay.box_angle)]); pix.append(int((sim.masks("top") == 2).sum()))
from PIL import Image; Image.fromarray(np.concatenate(imgs[:4], 1)).save(f"cam_{sys.argv[3] if len(sys.argv)>3 else 'x'}.png")
with torch.no_grad():
    out = pvr.encode(torch.from_numpy(np.stack(imgs)))
G = out.global_feat.numpy(); M = out.tokens.numpy()  # (N, 49, C)
Y = np.asarray(xy)
def loo(X, Y, lam):
    X = (X - X.mean(0)) / (X.std(0) + 1e-6); n = len(X); err = []
    for i in range(n):
        m = np.arange(n) != i; Xt, Yt = X[m], Y[m]; mu = Yt.mean(0)
        K = Xt @ Xt.T; a = np.linalg.solve(K + lam * np.eye(n - 1), Yt - mu)
        err.append(X[i] @ Xt.T @ a + mu - Y[i])
    return np.asarray(err)
res = {"box_pixels_median": int(np.median(pix)), "box_pixels_min": int(min(pix))}
for name, X in (("global", G), ("tokens_flat", M.reshape(len(M), -1)), ("map_mean", M.mean(-1))):
    best = None
    for lam in (1, 10, 100, 1000, 10000):
        e = loo(X, Y, lam); mm = 1000 * np.sqrt((e[:, :2] ** 2).sum(1)).mean(); deg = np.abs(e[:, 2]).mean()
        if best is None or mm < best[1]: best = (lam, round(mm, 1), round(deg, 1))
    res[name] = best
print(json.dumps(res))
