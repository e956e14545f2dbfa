"""Rule sam2_iou: SAM2 masks against the simulator's, per task and label (robot, object, both)."""

from afa.analysis import sam2_iou
from afa.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
sam2_iou(list(snakemake.input.frames), snakemake.output[0], sam2_checkpoint=snakemake.input.checkpoint)
