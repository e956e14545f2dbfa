"""Rule real_table: IQM table of the offline action error and its figure."""

from afa.core.utils import setup_logging
from afa.robots.offline import offline_table, plot_offline

setup_logging(snakemake.log[0])
out = snakemake.output
offline_table(list(snakemake.input), out.table, out.table_md, reps=snakemake.params.reps, seed=0)
plot_offline(out.table, out.fig)
