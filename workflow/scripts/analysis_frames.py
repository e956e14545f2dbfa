"""Rule analysis_frames: frames of every domain with simulator masks, for the attention metrics."""

from afa.analysis import make_analysis_frames
from afa.envs import EnvConfig
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
make_analysis_frames(
    EnvConfig(**snakemake.params.env),
    snakemake.params.domains,
    snakemake.params.frames_per_domain,
    snakemake.output[0],
)
