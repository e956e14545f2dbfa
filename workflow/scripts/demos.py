"""Rules demos and demos_val: scripted-expert demonstrations of one task (split train or val)."""

from afa.config import DemoConfig
from afa.demos import generate_demos
from afa.envs import EnvConfig
from afa.utils import setup_logging

log = setup_logging(snakemake.log[0])
stats = generate_demos(
    DemoConfig(**snakemake.params.demos),
    EnvConfig(**snakemake.params.env),
    snakemake.output[0],
    split=snakemake.params.split,
)
log.info("demos done: %s", stats)
