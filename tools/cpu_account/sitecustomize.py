"""Per-process CPU accounting for tools/cpu_account.py: with ``AFA_CPU_ACCOUNT`` set to a file, every Python
process that starts with this folder on ``PYTHONPATH`` appends one line to it when it exits:

    CPU seconds (user + sys, its own) <TAB> heavy modules imported <TAB> what it ran

A process that is killed writes nothing; the tool counts its CPU with the machine's rest.
"""

import atexit
import os
import resource
import sys

_HEAVY = ("torch", "torch._dynamo", "timm", "mujoco", "lerobot", "matplotlib.pyplot", "pandas", "snakemake")


def _record() -> None:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    argv0 = sys.argv[0] if sys.argv and sys.argv[0] else "-"
    what = os.path.basename(argv0)
    if what == "__main__.py":  # python -m package
        what = os.path.basename(os.path.dirname(argv0))
    heavy = "+".join(name for name in _HEAVY if name in sys.modules)
    line = f"{usage.ru_utime + usage.ru_stime:.2f}\t{heavy}\t{what}\n"
    try:
        with open(os.environ["AFA_CPU_ACCOUNT"], "a") as out:  # one short append per process
            out.write(line)
    except OSError:
        pass


if os.environ.get("AFA_CPU_ACCOUNT"):
    atexit.register(_record)
