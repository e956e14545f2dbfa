"""Rule real_offline: action error of every seed's policy on one held-out real split."""

from afa.lerobot.offline import write_offline_csv
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
write_offline_csv(
    list(snakemake.input.policies),
    snakemake.input.features,
    snakemake.input.demos,
    snakemake.output[0],
    tolerance=snakemake.params.tolerance,
)
