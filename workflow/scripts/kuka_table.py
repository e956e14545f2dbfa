"""Rule kuka_table: reports/table_real_world_push.md from the pushing twin's episodes."""

from afa.core.utils import setup_logging
from afa.robots.kuka_eval import kuka_table

setup_logging(snakemake.log[0])
kuka_table(list(snakemake.input), snakemake.output.md, snakemake.output.csv, reps=snakemake.params.reps)
