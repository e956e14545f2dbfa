"""Rule baseline_train: one LeRobot baseline (ACT / Diffusion Policy) trained by lerobot-train."""

from afa.core.utils import resolve_device, set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.baselines import train_baseline  # noqa: E402

p = dict(snakemake.params.train)
wc = snakemake.wildcards
with open(snakemake.log[0], "a") as log_file:
    train_baseline(snakemake.input[0], wc.baseline, snakemake.output[0], steps=p["steps"], batch_size=p["batch_size"],
                   seed=int(wc.seed), task=wc.task, device=resolve_device(p["device"]),
                   backbone_weights=p["backbone_weights"], policy_args=p["policy_args"], threads=snakemake.threads,
                   log_file=log_file)  # fmt: skip
