"""Rule report: success tables (IQM, 95% stratified-bootstrap intervals), paired differences, capacity, Fig. 4."""

from afa.core.utils import setup_logging
from afa.report.capacity import write_capacity_table
from afa.report.figures import plot_results
from afa.report.tables import aggregate

setup_logging(snakemake.log[0])
out = snakemake.output
aggregate(
    list(snakemake.input.rollouts),
    out.table,
    out.table_md,
    out.per_task,
    out.per_task_md,
    bootstrap_reps=snakemake.params.bootstrap_reps,
    seed=0,
    out_paired_csv=out.paired,
    out_averages_csv=out.averages,
)
write_capacity_table(list(snakemake.input.policies), out.capacity, out.capacity_csv)
plot_results(out.table, out.fig)
