"""Rule train: behaviour cloning of the policies of one (PVR, pooling, task), one folder per seed."""

from pathlib import Path

from afa.train import TrainConfig, train_policies
from afa.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
cfg = {k: v for k, v in snakemake.params.train.items() if k != "multi_seed"}
train_policies(
    snakemake.input.features,
    snakemake.input.demos,
    snakemake.wildcards.pooling,
    seeds=list(snakemake.params.seeds),
    cfg=TrainConfig(**cfg),
    out_dirs=[Path(p).parent for p in snakemake.output.policies],
)
