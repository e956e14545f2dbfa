"""Rule fetch_weight: download one PVR weight file, verify it, rename it into place, record it in the weights lock."""

from pathlib import Path

from afa.core.utils import setup_logging
from afa.pvr.weights import fetch_weights

setup_logging(snakemake.log[0])
fetch_weights(snakemake.params.pvr, Path(snakemake.output[0]).parent)
