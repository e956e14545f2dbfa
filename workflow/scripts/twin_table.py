"""Rule twin_table: a tabletop twin's Table II counterpart from its rollouts."""

from afa.core.utils import setup_logging
from afa.robots.twin_table import twin_table

setup_logging(snakemake.log[0])
twin_table(snakemake.params.world, list(snakemake.input), snakemake.output.md, snakemake.output.csv,
           reps=snakemake.params.reps)
