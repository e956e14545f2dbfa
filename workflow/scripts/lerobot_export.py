"""Rule lerobot_export: a task's demos as a LeRobot dataset."""

from afa.lerobot.export import export_demos
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
export_demos(
    snakemake.input[0],
    snakemake.output[0],
    fps=snakemake.params.fps,
    preset=snakemake.params.preset,
    crf=snakemake.params.crf,
)
