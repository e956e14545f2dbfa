"""Rule fig_attention_twin: PVR and PVR+AFA attention on frames of the twin's evaluation scenes (Fig. 6)."""

from pathlib import Path

from afa.core.utils import setup_logging
from afa.robots.offline import plot_attention_real

setup_logging(snakemake.log[0])
inp = snakemake.input


def domain_of(path: str) -> str:
    return Path(path).stem.rpartition("-")[2]  # {twin}-scenes-{domain}.h5


demos = {domain_of(d): d for d in inp.demos}
# every PVR's cache of every domain (plot_attention_real draws a policy on the caches of its own PVR only)
splits = [(domain_of(f), demos[domain_of(f)], f) for f in inp.features]
plot_attention_real(list(inp.policies), splits, snakemake.output[0], frames_per_split=snakemake.params.frames,
                    frames="the simulated SO-101 twin's frames")
