"""Rule kuka_eval: closed-loop episodes on the pushing twin through the deploy loop."""

from pathlib import Path

from afa.core.utils import setup_logging
from afa.sim import ensure_gl_backend, preload_torchvision

setup_logging(snakemake.log[0])
preload_torchvision()
ensure_gl_backend()
from afa.robots.kuka_eval import evaluate_kuka  # noqa: E402

k = snakemake.params.kuka
h, w = k["image_size"]
strips = Path(snakemake.output.strip).parent / f".{snakemake.wildcards.domain}"
evaluate_kuka(list(snakemake.input.policies), [snakemake.wildcards.domain], k["episodes"], k["max_steps"],
              snakemake.output.csv, weights_dir=snakemake.params.weights_dir, strip_dir=strips, height=h, width=w)
(strips / f"{snakemake.wildcards.domain}.png").replace(snakemake.output.strip)
strips.rmdir()
