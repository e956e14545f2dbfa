"""Rule attention_metrics: attention mass, entropy and Jaccard of one policy's attention."""

from afa.analysis import attention_metrics
from afa.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
attention_metrics(
    snakemake.input.frames,
    snakemake.wildcards.pvr,
    snakemake.wildcards.pooling,
    snakemake.input.policy,
    snakemake.output[0],
    mask_source=snakemake.params.mask_source,
    sam2_checkpoint=snakemake.params.sam2_checkpoint,
    weights_dir=snakemake.params.weights_dir,
)
