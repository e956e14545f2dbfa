"""Rule fig_attention_twin: PVR and PVR+AFA attention on frames of the twin's evaluation scenes (Fig. 6)."""

from pathlib import Path

from afa.core.utils import setup_logging
from afa.robots.offline import plot_attention_real

setup_logging(snakemake.log[0])
inp = snakemake.input
splits = [(Path(d).stem.rpartition("-")[2], d, f) for d, f in zip(inp.demos, inp.features)]
plot_attention_real(list(inp.policies), splits, snakemake.output[0], frames_per_split=snakemake.params.frames,
                    frames="the simulated SO-101 twin's frames")
