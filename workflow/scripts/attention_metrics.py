"""Rule attention_metrics: attention mass, entropy and Jaccard of each seed's policy."""

from afa.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.analysis import attention_metrics  # noqa: E402
from afa.pvr import create_pvr  # noqa: E402

pvr = create_pvr(snakemake.wildcards.pvr, weights_dir=snakemake.params.weights_dir)
for policy, out_csv in zip(snakemake.input.policies, snakemake.output, strict=True):
    attention_metrics(
        snakemake.input.frames,
        pvr,
        snakemake.wildcards.pooling,
        policy,
        out_csv,
        mask_source=snakemake.params.mask_source,
        sam2_checkpoint=snakemake.params.sam2_checkpoint,
        weights_dir=snakemake.params.weights_dir,
    )
