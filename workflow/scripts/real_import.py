"""Rule real_import: one split of a real LeRobot dataset in the demos layout."""

from afa.core.utils import setup_logging
from afa.robots.importer import import_split
from afa.robots.source import RealDataset

setup_logging(snakemake.log[0])
import_split(
    RealDataset.from_dict(snakemake.params.real["entry"]),
    snakemake.params.real["split"],
    snakemake.output[0],
)
