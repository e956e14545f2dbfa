"""Rule attention_metrics: attention mass, entropy and Jaccard of each seed's policy on cached frame features."""

from afa.core.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.analysis.metrics import attention_metrics  # noqa: E402

inp = snakemake.input
policies = list(inp.policies) or [None] * len(snakemake.output)
for policy, out_csv in zip(policies, snakemake.output, strict=True):
    attention_metrics(inp.frames, inp.features, inp.masks, snakemake.wildcards.pooling, policy, out_csv)
