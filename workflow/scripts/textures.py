"""Rule textures: contact sheet of the 30 out-of-domain table textures."""

from afa.core.utils import setup_logging
from afa.sim.scenes import texture_contact_sheet

setup_logging(snakemake.log[0])
texture_contact_sheet(snakemake.output[0])
