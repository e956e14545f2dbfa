"""Rule evaluate: closed-loop rollouts of each seed's policy in every configured domain."""

from afa.core.config import EvalConfig
from afa.core.utils import set_threads, setup_logging
from afa.sim.metaworld import EnvConfig

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.evaluation.evaluate import evaluate_policy  # noqa: E402
from afa.pvr import create_pvr  # noqa: E402  (after set_threads; before any rendering)

# n_envs changes no result (rollouts are seeded per (seed, domain, rollout)), so it is read from the
# config rather than from params: changing it reruns nothing.
cfg = EvalConfig(**snakemake.params.evaluate, n_envs=snakemake.config["evaluate"]["n_envs"])
pvr = create_pvr(snakemake.wildcards.pvr, weights_dir=snakemake.params.weights_dir, device=cfg.resolved_device())
out = snakemake.output
for policy, rollouts, frames in zip(snakemake.input.policies, out.rollouts, out.frames, strict=True):
    evaluate_policy(policy, pvr, EnvConfig(**snakemake.params.env), cfg, rollouts, frames)
