"""Rule report: success tables (IQM, 95% stratified-bootstrap intervals), AFA minus raw PVR, Fig. 4."""

from afa.core.utils import setup_logging
from afa.report.figures import plot_results
from afa.report.tables import aggregate

setup_logging(snakemake.log[0])
out = snakemake.output
aggregate(
    list(snakemake.input),
    out.table,
    out.table_md,
    out.per_task,
    out.per_task_md,
    bootstrap_reps=snakemake.params.bootstrap_reps,
    seed=0,
    out_paired_csv=out.paired,
    out_averages_csv=out.averages,
)
plot_results(out.table, out.fig)
