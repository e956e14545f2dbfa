"""Rule report: success tables (IQM, 95% stratified-bootstrap intervals), paired differences, capacity, Fig. 4,
and the raw per-run results they come from (reports/runs.csv)."""

from afa.core.utils import setup_logging
from afa.report.capacity import write_capacity_table
from afa.report.snapshot import render_success, source_commit, write_runs

setup_logging(snakemake.log[0])
out = snakemake.output
rollouts = list(snakemake.input.rollouts)
render_success(
    rollouts,
    "reports",
    snakemake.params.bootstrap_reps,
    seed=0,
    out_csv=out.table,
    out_md=out.table_md,
    out_per_task_csv=out.per_task,
    out_per_task_md=out.per_task_md,
    out_paired_csv=out.paired,
    out_averages_csv=out.averages,
    out_fig=out.fig,
)
write_runs(rollouts, out.runs, source_commit())
write_capacity_table(list(snakemake.input.policies), out.capacity, out.capacity_csv)
