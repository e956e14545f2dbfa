"""Rules features, features_val and frame_features: frozen PVR features of a file of frames.

The frames are the rule's first input (`demos`: a task's demonstrations, or `frames`: its analysis frames);
the cache layout is the same. `source_rule` names the rule that made them, for the error messages.
"""

from afa.core.utils import set_threads, setup_logging

setup_logging(snakemake.log[0])
set_threads(snakemake.threads)
from afa.pvr.features import extract_features  # noqa: E402

extract_features(
    snakemake.wildcards.pvr,
    snakemake.input[0],
    snakemake.output[0],
    weights_dir=snakemake.params.weights_dir,
    batch_size=snakemake.params.batch_size,
    device=snakemake.params.device,
    source_rule=snakemake.params.source_rule,
)
