"""Rule table_pvrs: the paper's Table I from the PVR registry."""

from afa.core.utils import setup_logging
from afa.report.tables import write_pvr_table

setup_logging(snakemake.log[0])
write_pvr_table(snakemake.output[0])
