"""Rule analysis_report: the paper's Fig. 5 (attention metrics vs OOD success) and Fig. 1 (heatmaps)."""

from afa.analysis.correlations import correlations, pvr_has_attention
from afa.analysis.figures import plot_attention, plot_correlations
from afa.core.utils import setup_logging

setup_logging(snakemake.log[0])
inp, out = snakemake.input, snakemake.output
vit = pvr_has_attention(list(inp.features))  # which PVRs are ViTs (CLS attention), from their feature caches
correlations(list(inp.metrics), inp.success, out.table, out.table_md, bootstrap_reps=snakemake.params.bootstrap_reps,
             seed=0, has_attention=vit)  # fmt: skip
plot_correlations(out.table, list(inp.metrics), inp.success, out.fig, has_attention=vit)
plot_attention(list(inp.frames), list(inp.features), list(inp.policies), out.fig_attention)
