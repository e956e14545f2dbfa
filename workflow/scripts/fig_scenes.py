"""Rule fig_scenes: the paper's Fig. 3 (scenes of every domain) with the simulator's masks."""

from afa.core.utils import setup_logging
from afa.sim.metaworld import EnvConfig
from afa.sim.scenes import draw_scenes

setup_logging(snakemake.log[0])
env = snakemake.params.env
draw_scenes(
    [EnvConfig(task=t, **env) for t in snakemake.params.tasks],
    snakemake.output[0],
    n_per_domain=snakemake.params.n_per_domain,
    seed=snakemake.params.seed,
)
