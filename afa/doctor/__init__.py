"""The preflight (``python -m afa.doctor``): what a run needs, checked before its first job.

Python stack, GL backend and a rendered frame, CUDA and the device each job will see, the weights
(present and locked), free disk against the run's projected cache and checkpoint sizes, and memory per
job against the profile's requests. Every failure names its fix. The workflow runs it as the first job
of a cluster run (rule ``preflight``).

    from afa.doctor import run_checks
    results = run_checks(cfg, device="cpu")      # [Check(name, ok, detail, fix), ...]
"""

from afa.doctor.checks import Check, run_checks
from afa.doctor.sizes import Projection, project_sizes, pvr_dims

__all__ = ["Check", "Projection", "project_sizes", "pvr_dims", "run_checks"]
