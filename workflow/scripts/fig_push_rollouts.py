"""Rule fig_push_rollouts: the Fig. 7 counterpart from the pushing twin's frame strips."""

from afa.core.utils import setup_logging
from afa.robots.kuka_report import fig_push_rollouts

setup_logging(snakemake.log[0])
fig_push_rollouts(list(zip(snakemake.params.labels, snakemake.input)), snakemake.output[0],
                  f"KUKA iiwa 14 pushing twin, domain {snakemake.params.domain}: top camera, every 15th step")
