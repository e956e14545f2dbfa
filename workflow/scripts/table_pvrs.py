"""Rule table_pvrs: the paper's Table I from the PVR registry."""

from afa.report import write_pvr_table
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
write_pvr_table(snakemake.output[0])
