import sys, numpy as np
import afa.sim.so101.env as envmod
from afa.sim.so101 import TwinSim, sample_layout, DEMO_SEED
from afa.sim.so101.expert import grasp_point
from PIL import Image
sim = TwinSim(); outs = []
for h in sys.argv[1:]:
    envmod.HOME_DEG = tuple(float(v) for v in h.split(","))
    pix = []
    for e in range(20):
        sim.reset(sample_layout("id", DEMO_SEED, e))
        for _ in range(3): sim.step(np.asarray(envmod.HOME_DEG))
        pix.append(int((sim.masks("top") == 2).sum()))
    gp = grasp_point(sim.model, sim.data)
    print(h, "median", np.median(pix), "min", min(pix), "gp", gp.round(3), "joints", sim.joints.round(1))
    outs.append(sim.render("top"))
Image.fromarray(np.concatenate(outs, 1)).save("pose.png")
