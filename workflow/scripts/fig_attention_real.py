"""Rule fig_attention_real: AFA query attention on held-out real frames."""

from pathlib import Path

from afa.core.utils import setup_logging
from afa.robots.offline import plot_attention_real

setup_logging(snakemake.log[0])
inp = snakemake.input
features = {(Path(f).parent.name, Path(f).stem): f for f in inp.features}
splits = []
for demos in inp.demos:
    stem = Path(demos).stem
    label = stem.partition("-")[2]
    splits += [(label, demos, f) for (pvr, s), f in features.items() if s == stem]
plot_attention_real(list(inp.policies), splits, snakemake.output[0], frames_per_split=snakemake.params.frames)
