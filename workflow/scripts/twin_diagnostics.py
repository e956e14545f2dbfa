"""Rule twin_diagnostics: the SO-101 twin's diagnostic ladder (reports/twin_diagnostics.md)."""

from pathlib import Path

from afa.core.config import TrainConfig
from afa.core.utils import set_threads, setup_logging
from afa.sim import ensure_gl_backend, preload_torchvision

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
preload_torchvision()
ensure_gl_backend()
from afa.robots.twin_diagnostics import run_ladder  # noqa: E402

inp, t = snakemake.input, snakemake.params.twin
poolings = list(snakemake.params.poolings)
per = len(inp.policies) // len(poolings)
policies = {p: list(inp.policies[k * per : (k + 1) * per]) for k, p in enumerate(poolings)}
h, w = t["image_size"]
run_ladder(Path(inp.dataset).parent.parent, inp.demos, inp.test_demos, inp.features, inp.test_features, policies,
           list(inp.evals), snakemake.output.md, snakemake.output.csv, snakemake.output.png,
           TrainConfig(**snakemake.params.train), t["max_steps"], t["demo_max_steps"],
           n_train_layouts=t["diagnostics_layouts"], weights_dir=snakemake.params.weights_dir, height=h, width=w)
