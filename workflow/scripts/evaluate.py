"""Rule evaluate: closed-loop rollouts of one policy in every configured domain."""

from afa.envs import EnvConfig
from afa.evaluate import EvalConfig, evaluate_policy
from afa.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
evaluate_policy(
    snakemake.input.policy,
    snakemake.wildcards.pvr,
    EnvConfig(**snakemake.params.env),
    EvalConfig(**snakemake.params.evaluate),
    snakemake.output.rollouts,
    snakemake.output.frames,
    weights_dir=snakemake.params.weights_dir,
)
