"""Rule real_offline: action error of every seed's policy on one held-out real split."""

from afa.core.utils import setup_logging
from afa.robots.offline import write_offline_csv

setup_logging(snakemake.log[0])
write_offline_csv(
    list(snakemake.input.policies),
    snakemake.input.features,
    snakemake.input.demos,
    snakemake.output[0],
    tolerance=snakemake.params.tolerance,
)
