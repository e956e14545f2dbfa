"""Rules train and real_train: behaviour cloning of a (PVR, pooling, task or real dataset)'s policies.

The rule's params say how: `action_norm` ("none" for the simulator's [-1, 1] actions, "minmax" for a real
robot's joint targets, so that the tanh learns the training range) and `stacked` ("never": one seed per job,
a seed's policy must not depend on which seeds are configured; "on_cuda": the seeds of a real dataset
stacked in one vmapped model when the device is a GPU). On a CPU, a job given several threads trains its seeds
in that many worker processes, one torch thread each (afa.policy.parallel_seeds: the same bits as one seed
trained alone).
"""

from pathlib import Path

from afa.core.config import TrainConfig
from afa.core.utils import resolve_device, set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.policy.parallel_seeds import train_seeds  # noqa: E402

cfg = TrainConfig(**snakemake.params.train)
stacked = {
    "never": False,
    "on_cuda": cfg.multi_seed and resolve_device(cfg.device).startswith("cuda"),
}[snakemake.params.stacked]
train_seeds(
    snakemake.input.features,
    snakemake.input.demos,
    snakemake.wildcards.pooling,
    seeds=list(snakemake.params.seeds),
    cfg=cfg,
    out_dirs=[Path(p).parent for p in snakemake.output.policies],
    pooling_params=snakemake.params.pooling_params,
    val_features_path=snakemake.input.get("val_features"),
    val_demos_path=snakemake.input.get("val_demos"),
    stacked=stacked,
    action_norm=snakemake.params.action_norm,
    threads=snakemake.threads,
    log_file=snakemake.log[0],
)
