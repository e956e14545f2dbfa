"""afa.policy.parallel_seeds: a multi-seed job's seeds in worker processes give the serial path's bits."""

from __future__ import annotations

import logging

import pytest
import torch
from test_train import PARAMS, small_cfg, write_synthetic

from afa.core.utils import set_threads
from afa.policy.model import load_policy
from afa.policy.parallel_seeds import train_seeds, worker_count
from afa.policy.train import train_policies

FILES = ("policy.pt", "train_curve.csv", "train_curve.png")


def test_worker_count():
    cfg = small_cfg()
    assert worker_count(2, 3, cfg, stacked=False) == 2
    assert worker_count(4, 3, cfg, stacked=False) == 3
    assert worker_count(1, 3, cfg, stacked=False) == 0  # one thread: in this process
    assert worker_count(2, 1, cfg, stacked=False) == 0  # one seed: in this process
    assert worker_count(2, 3, cfg, stacked=True) == 0  # stacked seeds (a GPU): one vmapped model
    assert worker_count(2, 3, small_cfg(device="cuda"), stacked=False) == 0


@pytest.mark.parametrize("pooling", ["afa", "tl"])
def test_parallel_seeds_give_the_serial_bits(tmp_path, pooling):
    """3 seeds over 2 workers (one seed waits for a free worker) against the serial path at one thread."""
    feat, demos = write_synthetic(tmp_path)
    vfeat, vdemos = write_synthetic(tmp_path, episodes=2, seed=1, name="-val")
    cfg = small_cfg(steps=12, eval_every=4)
    seeds = [0, 5, 9]
    kw = dict(pooling_params=PARAMS[pooling], val_features_path=vfeat, val_demos_path=vdemos)
    serial = [tmp_path / "serial" / f"seed{s}" for s in seeds]
    par = [tmp_path / "parallel" / f"seed{s}" for s in seeds]
    set_threads(1)
    train_policies(feat, demos, pooling, seeds, cfg, serial, progress=False, **kw)
    log_file = tmp_path / "train.log"
    train_seeds(feat, demos, pooling, seeds, cfg, par, threads=2, log_file=log_file, **kw)
    for s, a, b in zip(seeds, serial, par):
        assert sorted(p.name for p in b.iterdir()) == sorted(FILES)  # no temporary files left behind
        pa, ca = load_policy(a / "policy.pt")
        pb, cb = load_policy(b / "policy.pt")
        sa, sb = pa.state_dict(), pb.state_dict()
        assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa), f"seed {s}"
        assert ca == cb
        assert (a / "train_curve.csv").read_bytes() == (b / "train_curve.csv").read_bytes()
    text = log_file.read_text()
    assert all(f"[seed {s}]" in text for s in seeds)  # each worker logged into the job's log


def test_a_failing_worker_names_its_seed(tmp_path):
    feat, demos = write_synthetic(tmp_path)
    cfg = small_cfg(steps=4, lr=1e30, warmup_steps=0)  # the loss overflows: FloatingPointError in the worker
    outs = [tmp_path / f"seed{s}" for s in (0, 1)]
    with pytest.raises(RuntimeError, match=r"(?s)training seed \d of pooling 'global' failed.*NaN/inf"):
        train_seeds(feat, demos, "global", [0, 1], cfg, outs, threads=2)
    assert not any((o / "policy.pt").exists() for o in outs)


def test_one_thread_trains_in_process(tmp_path, caplog):
    feat, demos = write_synthetic(tmp_path)
    outs = [tmp_path / f"seed{s}" for s in (0, 1)]
    with caplog.at_level(logging.INFO, logger="afa.policy.parallel_seeds"):
        train_seeds(feat, demos, "global", [0, 1], small_cfg(steps=4, warmup_steps=0), outs, threads=1)
    assert all((o / "policy.pt").is_file() for o in outs)
    assert "worker processes" not in caplog.text
    with pytest.raises(ValueError, match="2 seeds but 1 output folders"):
        train_seeds(feat, demos, "global", [0, 1], small_cfg(steps=4, warmup_steps=0), outs[:1], threads=2)
