"""Rule twin_scenes: frames of the expert in one evaluation scene of a domain, for the attention figure."""

from afa.core.utils import setup_logging
from afa.sim import ensure_gl_backend

setup_logging(snakemake.log[0])
ensure_gl_backend()
from afa.sim.so101.scenes import write_scene_frames  # noqa: E402

t = snakemake.params.twin
h, w = t["image_size"]
write_scene_frames(snakemake.output[0], snakemake.wildcards.domain, snakemake.params.seed, t["attention_frames"],
                   h, w, camera=t["camera"])
