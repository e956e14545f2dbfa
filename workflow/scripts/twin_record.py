"""Rule twin_record: a tabletop world's expert demonstrations through LeRobot's dataset writer."""

from afa.core.utils import setup_logging
from afa.sim import ensure_gl_backend

setup_logging(snakemake.log[0])
ensure_gl_backend()
from afa.sim.tabletop import get_world, record_demos  # noqa: E402

t = snakemake.params.cfg
h, w = t["image_size"]
record_demos(get_world(snakemake.params.world), snakemake.params.root, n_episodes=t["demos"], height=h, width=w,
             max_steps=t["demo_max_steps"], noise_deg=t["noise_deg"], video=t["video"])
