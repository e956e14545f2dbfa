"""Rule kuka_record: the pushing expert's demonstrations through LeRobot's dataset writer."""

from afa.core.utils import setup_logging
from afa.sim import ensure_gl_backend

setup_logging(snakemake.log[0])
ensure_gl_backend()
from afa.sim.kuka import record_demos  # noqa: E402

k = snakemake.params.kuka
h, w = k["image_size"]
record_demos(snakemake.params.root, n_episodes=k["demos"], height=h, width=w, max_steps=k["demo_max_steps"],
             video=k["video"])
