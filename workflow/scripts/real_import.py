"""Rule real_import: one split of a real LeRobot dataset in the demos layout."""

from afa.lerobot.importer import import_split
from afa.lerobot.source import RealDataset
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
import_split(
    RealDataset.from_dict(snakemake.params.real["entry"]),
    snakemake.params.real["split"],
    snakemake.output[0],
)
