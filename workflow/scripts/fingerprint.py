"""Rule fingerprint: the machine, numeric mode and library versions of this results tree."""

from afa.core.fingerprint import write_fingerprint
from afa.core.utils import setup_logging

log = setup_logging(snakemake.log[0])
fp = write_fingerprint(snakemake.output.json, snakemake.output.md, snakemake.params.mode)
log.info("fingerprint: %s, ATen %s, numerics.mode %s (pinned: %s)", fp["cpu"], fp["aten_cpu_capability"],
         fp["mode"], fp["pinned"])  # fmt: skip
