"""Rule baseline_evaluate: closed-loop rollouts of one LeRobot baseline in every configured domain."""

from afa.core.config import EvalConfig
from afa.core.utils import resolve_device, set_threads, setup_logging
from afa.sim.metaworld import EnvConfig

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.evaluation.baselines import evaluate_baseline  # noqa: E402

cfg = EvalConfig(**snakemake.params.evaluate, n_envs=snakemake.config["evaluate"]["n_envs"])
evaluate_baseline(snakemake.input[0], EnvConfig(**snakemake.params.env), cfg, snakemake.output.rollouts,
                  snakemake.output.frames, device=resolve_device(snakemake.params.device))  # fmt: skip
