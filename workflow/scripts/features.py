"""Rule features: frozen PVR features of a task's demonstration frames."""

from afa.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.features import extract_features  # noqa: E402

extract_features(
    snakemake.wildcards.pvr,
    snakemake.input.demos,
    snakemake.output[0],
    weights_dir=snakemake.params.weights_dir,
    batch_size=snakemake.params.batch_size,
    device=snakemake.params.device,
)
