"""Rule train: behaviour cloning of one seed's policy of a (PVR, pooling, task)."""

from pathlib import Path

from afa.config import TrainConfig
from afa.utils import set_threads, setup_logging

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
    val_features_path=snakemake.input.get("val_features"),
    val_demos_path=snakemake.input.get("val_demos"),
    stacked=False,  # one seed per job (a seed's policy must not depend on which seeds are configured)
)
