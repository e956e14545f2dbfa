"""Rule train: behaviour cloning of the policies of one (PVR, pooling, task), one folder per seed."""

from pathlib import Path

from afa.utils import resolve_device, set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.train import TrainConfig, train_policies  # noqa: E402

params = dict(snakemake.params.train)
multi_seed = params.pop("multi_seed")
params["device"] = resolve_device(params.get("device", "cpu"))
params["hidden"] = tuple(params["hidden"])
train_policies(
    snakemake.input.features,
    snakemake.input.demos,
    snakemake.wildcards.pooling,
    seeds=list(snakemake.params.seeds),
    cfg=TrainConfig(**params),
    out_dirs=[Path(p).parent for p in snakemake.output.policies],
    # Stacked parameters (vmap) pay off on a GPU; on a CPU the seeds train one after another in this
    # same process, which measured faster (AFA, C=1280, 2 seeds: 7.2 vs 5.3 steps/s; bench/README.md).
    batched=multi_seed and params["device"].startswith("cuda"),
)
