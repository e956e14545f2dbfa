"""Rule analysis_report: Fig. 5 (attention metrics vs OOD success) and Figs. 1/7 (heatmaps)."""

from afa.analysis_figures import plot_attention, plot_correlations
from afa.correlations import correlations
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
inp, out = snakemake.input, snakemake.output
correlations(list(inp.metrics), inp.success, out.table, out.table_md, bootstrap_reps=snakemake.params.bootstrap_reps,
             seed=0)  # fmt: skip
plot_correlations(out.table, list(inp.metrics), inp.success, out.fig)
plot_attention(list(inp.frames), list(inp.features), list(inp.policies), out.fig_attention)
