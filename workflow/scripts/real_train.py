"""Rule real_train: policies of one (PVR, pooling, real dataset), actions normalised per joint."""

from pathlib import Path

from afa.config import TrainConfig
from afa.utils import resolve_device, set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.train import train_policies  # noqa: E402

cfg = TrainConfig(**snakemake.params.train)
train_policies(
    snakemake.input.features,
    snakemake.input.demos,
    snakemake.wildcards.pooling,
    seeds=list(snakemake.params.seeds),
    cfg=cfg,
    out_dirs=[Path(p).parent for p in snakemake.output.policies],
    pooling_params=snakemake.params.pooling_params,
    stacked=cfg.multi_seed and resolve_device(cfg.device).startswith("cuda"),
    action_norm="minmax",  # joint targets, not [-1, 1]: the tanh learns the training range
)
