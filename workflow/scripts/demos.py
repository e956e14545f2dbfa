"""Rules demos and demos_val: scripted-expert demonstrations of one task (split train or val)."""

from afa.core.config import DemoConfig
from afa.core.utils import setup_logging
from afa.sim.demos import generate_demos
from afa.sim.metaworld import EnvConfig

log = setup_logging(snakemake.log[0])
stats = generate_demos(
    DemoConfig(**snakemake.params.demos),
    EnvConfig(**snakemake.params.env),
    snakemake.output[0],
    split=snakemake.params.split,
)
log.info("demos done: %s", stats)
