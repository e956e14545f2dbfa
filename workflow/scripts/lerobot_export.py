"""Rule lerobot_export: a task's demos as a LeRobot dataset."""

from afa.core.utils import setup_logging
from afa.robots.export import export_demos

setup_logging(snakemake.log[0])
export_demos(
    snakemake.input[0],
    snakemake.output[0],
    fps=snakemake.params.fps,
    preset=snakemake.params.preset,
    crf=snakemake.params.crf,
)
