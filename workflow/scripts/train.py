"""Rule train: behaviour cloning of the policies of one (PVR, pooling, task), one folder per seed."""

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
    val_features_path=snakemake.input.get("val_features"),
    val_demos_path=snakemake.input.get("val_demos"),
    # Stacked parameters (vmap) pay off on a GPU; on a CPU the seeds train one after another in this
    # same process, which measured faster (AFA, C=1280, 2 seeds: 7.2 vs 5.3 steps/s; bench/README.md).
    stacked=cfg.multi_seed and resolve_device(cfg.device).startswith("cuda"),
)
