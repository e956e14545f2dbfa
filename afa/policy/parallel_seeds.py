"""The seeds of one training job in parallel worker processes, one torch thread each (issue 41).

A job that trains several seeds of one (PVR, pooling, dataset) (rules ``real_train``, ``twin_train``,
``kuka_train``) gets ``threads`` cores from Snakemake. One process stepping the seeds one after another
(:class:`afa.policy.seeds.SequentialSeeds`) keeps one core busy; more intra-op threads would change the
floating-point sums, and with them the bits. :func:`train_seeds` instead starts ``min(threads, seeds)``
worker processes (``python -m afa.policy.parallel_seeds``), each training one seed at a time with ONE torch
thread through the same :func:`afa.policy.train.train_policies`: each seed's policy, curve and plot are the
bits of that seed trained alone in one thread (tested), written atomically by the worker that trained it.

On a GPU, or with one seed or one thread, it is :func:`~afa.policy.train.train_policies` in this process.
A worker that fails stops the others; the error names the seed and ends with the worker's last log lines.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from afa.core.config import TrainConfig
from afa.core.utils import resolve_device, set_threads

__all__ = ["train_seeds", "worker_count"]
log = logging.getLogger("afa.policy.parallel_seeds")

_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "LP_NUM_THREADS")


def worker_count(threads: int, n_seeds: int, cfg: TrainConfig, stacked: bool) -> int:
    """Worker processes for a job: min(threads, seeds) on a CPU without stacking, else 0 (train in-process)."""
    if stacked or not resolve_device(cfg.device).startswith("cpu"):
        return 0
    n = min(int(threads), int(n_seeds))
    return n if n > 1 else 0


def train_seeds(features_path: str | os.PathLike, demos_path: str | os.PathLike, pooling: str, seeds: Sequence[int],
                cfg: TrainConfig, out_dirs: Sequence[str | os.PathLike], threads: int = 1, stacked: bool = False,
                log_file: str | os.PathLike | None = None, **kwargs: Any) -> None:
    """:func:`afa.policy.train.train_policies` over ``seeds``, in ``worker_count(...)`` processes when > 1.

    Args:
        threads: the cores the job was given (``snakemake.threads``).
        log_file: the job's log; the workers append their lines to it, each prefixed with its seed.
        kwargs: the other arguments of ``train_policies`` (pooling_params, val_features_path, val_demos_path,
            action_norm), passed through unchanged; they must be JSON values (they are, from a rule's params).
    Raises:
        ValueError for mismatched seeds and folders; RuntimeError naming the seed when a worker fails.
    """
    if len(out_dirs) != len(seeds):
        raise ValueError(f"{len(seeds)} seeds but {len(out_dirs)} output folders")
    workers = worker_count(threads, len(seeds), cfg, stacked)
    if workers == 0:
        from afa.policy.train import train_policies

        if resolve_device(cfg.device).startswith("cpu"):
            set_threads(1)  # the bits of every seed do not depend on the cores the job was given
        train_policies(features_path, demos_path, pooling, seeds=list(seeds), cfg=cfg, out_dirs=list(out_dirs),
                       stacked=stacked, **kwargs)  # fmt: skip
        return
    specs = [{"features_path": str(features_path), "demos_path": str(demos_path), "pooling": pooling, "seed": int(s),
              "cfg": asdict(cfg), "out_dir": str(d), "log_file": None if log_file is None else str(log_file),
              "kwargs": {k: (None if v is None else (str(v) if isinstance(v, Path) else v)) for k, v in kwargs.items()}}
             for s, d in zip(seeds, out_dirs)]  # fmt: skip
    log.info("pooling %s: %d seeds in %d worker processes, one torch thread each", pooling, len(seeds), workers)
    _run_workers(specs, workers)


def _run_workers(specs: list[dict[str, Any]], workers: int) -> None:
    env = {**os.environ, **dict.fromkeys(_THREAD_VARS, "1")}
    pending, running = list(reversed(specs)), []
    try:
        while pending or running:
            while pending and len(running) < workers:
                spec = pending.pop()
                err = tempfile.TemporaryFile(mode="w+")  # a file, not a pipe: a chatty worker never blocks on it
                proc = subprocess.Popen([sys.executable, "-m", "afa.policy.parallel_seeds"], stdin=subprocess.PIPE,
                                        stdout=subprocess.DEVNULL, stderr=err, env=env, text=True)  # fmt: skip
                proc.stdin.write(json.dumps(spec))
                proc.stdin.close()
                running.append((spec, proc, err))
            for spec, proc, err in list(running):
                if proc.poll() is None:
                    continue
                running.remove((spec, proc, err))
                err.seek(0)
                lines = err.read().strip().splitlines()
                err.close()
                if proc.returncode != 0:
                    tail = "\n".join(lines[-15:])
                    raise RuntimeError(f"training seed {spec['seed']} of pooling {spec['pooling']!r} failed in its worker "
                                       f"process (exit code {proc.returncode}); its last lines:\n{tail}")  # fmt: skip
            time.sleep(0.2)
    finally:
        for _, proc, err in running:  # only after a failure: stop the others (their outputs are not complete)
            proc.kill()
            proc.wait()
            err.close()


def _worker(spec: dict[str, Any]) -> None:
    """Train one seed in this process with one torch thread (the worker's side of :func:`train_seeds`)."""
    set_threads(1)
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if spec["log_file"]:
        handlers.append(logging.FileHandler(spec["log_file"], mode="a"))
    logging.basicConfig(level=logging.INFO, handlers=handlers, force=True,
                        format=f"%(asctime)s %(levelname)s %(name)s [seed {spec['seed']}]: %(message)s")  # fmt: skip
    from afa.policy.train import train_policies

    train_policies(spec["features_path"], spec["demos_path"], spec["pooling"], seeds=[spec["seed"]],
                   cfg=TrainConfig(**spec["cfg"]), out_dirs=[spec["out_dir"]], stacked=False, **spec["kwargs"])  # fmt: skip


if __name__ == "__main__":
    _worker(json.loads(sys.stdin.read()))
