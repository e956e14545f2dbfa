"""Rule real_train: policies of one (PVR, pooling, real dataset), actions normalised per joint."""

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
    batched=multi_seed and params["device"].startswith("cuda"),
    action_norm="minmax",  # joint targets, not [-1, 1]: the tanh learns the training range
)
