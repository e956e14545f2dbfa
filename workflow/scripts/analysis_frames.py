"""Rule analysis_frames: frames of every domain with simulator masks, for the attention metrics."""

from afa.analysis.frames import make_analysis_frames
from afa.core.utils import setup_logging
from afa.sim.metaworld import EnvConfig

setup_logging(snakemake.log[0])
p = snakemake.params
make_analysis_frames(EnvConfig(**p.env), p.domains, p.frames_per_domain, snakemake.output[0],
                     n_rollouts=p.n_rollouts, max_steps=p.max_steps)  # fmt: skip
