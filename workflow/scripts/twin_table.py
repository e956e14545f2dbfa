"""Rule twin_table: reports/table_real_world.md from the twin's rollouts."""

from afa.core.utils import setup_logging
from afa.robots.twin_eval import twin_table

setup_logging(snakemake.log[0])
twin_table(list(snakemake.input), snakemake.output.md, snakemake.output.csv, reps=snakemake.params.reps)
