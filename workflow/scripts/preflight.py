"""Rule preflight: ``python -m afa.doctor`` on the run's own config (``--config`` included), report to the output."""

import os
import sys

from afa.doctor.__main__ import main

cfg = os.path.splitext(snakemake.output[0])[0] + ".config.yaml"  # JSON is YAML
with open(cfg, "w") as f:
    f.write(snakemake.params.config)
with open(snakemake.log[0], "w") as log:
    sys.stdout = sys.stderr = log
    rc = main(["--configfile", cfg, "--directory", ".", "--out", snakemake.output[0]])
sys.stdout, sys.stderr = sys.__stdout__, sys.__stderr__
if rc:
    sys.exit(f"preflight failed (exit {rc}): read {snakemake.log[0]}; each failed check names its fix")
