"""Rule sam2_iou: SAM2 masks against the simulator's, per task and label (robot, object, both)."""

from afa.analysis.masks import sam2_iou
from afa.core.utils import setup_logging

setup_logging(snakemake.log[0])
sam2_iou(list(snakemake.input.frames), list(snakemake.input.masks), snakemake.output[0])
