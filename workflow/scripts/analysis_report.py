"""Rule analysis_report: Fig. 6 (attention metrics vs OOD success) and Figs. 1/7 (heatmaps)."""

from afa.analysis import correlations
from afa.analysis_figures import plot_attention, plot_correlations
from afa.utils import setup_logging

setup_logging(snakemake.log[0])
inp, out = snakemake.input, snakemake.output
correlations(list(inp.metrics), inp.success, out.table, out.table_md, reps=snakemake.params.reps, seed=0)
plot_correlations(out.table, list(inp.metrics), inp.success, out.fig)
plot_attention(list(inp.frames), list(inp.policies), snakemake.params.pvrs, out.fig_attention,
               weights_dir=snakemake.params.weights_dir)
