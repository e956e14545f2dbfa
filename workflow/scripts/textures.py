"""Rule textures: contact sheet of the 30 out-of-domain table textures."""

from afa.scenes import texture_contact_sheet
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
texture_contact_sheet(snakemake.output[0])
