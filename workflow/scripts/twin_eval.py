"""Rule twin_eval: closed-loop rollouts on a tabletop twin through the deploy loop."""

from pathlib import Path

from afa.core.utils import setup_logging
from afa.sim import ensure_gl_backend, preload_torchvision

setup_logging(snakemake.log[0])
preload_torchvision()
ensure_gl_backend()
from afa.robots.twin_eval import evaluate_twin  # noqa: E402

t = snakemake.params.cfg
h, w = t["image_size"]
domain = snakemake.wildcards.domain
strips = Path(snakemake.output.strip).parent / f".{domain}"
evaluate_twin(snakemake.params.world, list(snakemake.input.policies), [domain], t["rollouts"], t["max_steps"],
              snakemake.output.csv, weights_dir=snakemake.params.weights_dir, strip_dir=strips, height=h, width=w)
(strips / f"{domain}.png").replace(snakemake.output.strip)
strips.rmdir()
