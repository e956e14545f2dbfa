"""Rule masks: robot/object masks of a task's analysis frames from the simulator or SAM2."""

from afa.core.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.analysis.masks import make_masks  # noqa: E402

ckpt = snakemake.input.checkpoint
make_masks(snakemake.input.frames, snakemake.output[0], source=snakemake.wildcards.source,
           sam2_checkpoint=ckpt[0] if ckpt else None)  # fmt: skip
