"""Rule table_real_world_both: Table II with both columns from the two twins' tables."""

from afa.core.utils import setup_logging
from afa.robots.kuka_report import table_real_world_both

setup_logging(snakemake.log[0])
table_real_world_both(snakemake.input.pick, snakemake.input.push, snakemake.output[0])
