"""Rule twin_record: the twin expert's demonstrations through LeRobot's dataset writer."""

from afa.core.utils import setup_logging
from afa.sim import ensure_gl_backend

setup_logging(snakemake.log[0])
ensure_gl_backend()
from afa.sim.so101 import record_demos  # noqa: E402

t = snakemake.params.twin
h, w = t["image_size"]
record_demos(snakemake.params.root, n_episodes=t["demos"], height=h, width=w, max_steps=t["demo_max_steps"],
             noise_deg=t["noise_deg"], video=t["video"])
