"""Stage ``demos``: scripted-expert demonstrations of one task, written to ``results/demos/{task}.h5``.

Episode try ``i`` uses the layout (task, split, i): split "train" makes the training demonstrations
(``n_episodes`` of them, ``results/demos/{task}.h5``), split "val" the validation demonstrations
(``n_val_episodes``, ``results/demos/{task}-val.h5``), whose layouts no training or evaluation episode uses.
Only successful episodes are kept, up to ``n * max_tries_factor`` tries. Frames are appended to the HDF5
file episode by episode, so memory
stays at one episode whatever the number of demos. The file's layout, writer and reader are in
:mod:`afa.io.demos`.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import asdict
from importlib import metadata
from typing import Any

import numpy as np

import afa
from afa.core.config import DemoConfig
from afa.io import atomic_path
from afa.io import demos as demos_file
from afa.sim.metaworld import EnvConfig, layout_seed

__all__ = ["DemoConfig", "generate_demos"]

log = logging.getLogger("afa")


def _run_episode(env: Any, split: str, index: int, max_steps: int) -> dict[str, np.ndarray]:
    obs = env.reset(split, index)
    images, masks, proprio, actions, success = [], [], [], [], []
    for _ in range(max_steps):
        action = env.expert_action()
        images.append(obs.image)
        masks.append(obs.mask)
        proprio.append(obs.proprio)
        actions.append(action)
        obs, ok = env.step(action)
        success.append(ok)
    return {
        "images": np.stack(images),
        "masks": np.stack(masks),
        "proprio": np.stack(proprio).astype(np.float32),
        "actions": np.stack(actions).astype(np.float32),
        "success": np.asarray(success, dtype=bool),
    }


def _collect(f: Any, env: Any, cfg: DemoConfig, env_cfg: EnvConfig, split: str, n_wanted: int,
             progress: bool) -> tuple[list[int], list[int], int]:  # fmt: skip
    """Expert tries until ``n_wanted`` succeed (or the try budget is spent), each success appended to ``f``.

    Returns (the kept tries' indices, the frame offsets of the kept episodes, the number of tries).
    """
    from tqdm.auto import tqdm

    max_tries = n_wanted * cfg.max_tries_factor
    kept_tries: list[int] = []
    offsets = [0]
    n_tries = 0
    bar = tqdm(total=n_wanted, desc=f"demos {env_cfg.task} ({split})", unit="demo", disable=not progress)
    for index in range(max_tries):
        ep = _run_episode(env, split, index, cfg.max_steps)
        n_tries += 1
        ok = bool(ep["success"].any())
        log.info("%s try %d (layout seed %d): %s", env_cfg.task, index, layout_seed(env_cfg.task, split, index),
                 "success" if ok else "failure")  # fmt: skip
        if ok:
            demos_file.append_episode(f, ep, len(kept_tries))
            kept_tries.append(index)
            offsets.append(offsets[-1] + len(ep["actions"]))
            bar.update(1)
        bar.set_postfix(tries=n_tries)
        if len(kept_tries) == n_wanted:
            break
    bar.close()
    return kept_tries, offsets, n_tries


def generate_demos(
    cfg: DemoConfig, env_cfg: EnvConfig, out_path: str | os.PathLike, progress: bool = True, split: str = "train"
) -> dict[str, Any]:
    """Collect ``cfg.n_episodes`` (split "train") or ``cfg.n_val_episodes`` (split "val") successful expert
    episodes of ``env_cfg.task`` into ``out_path``.

    Args:
        cfg: how many episodes, their length and the try budget.
        split: "train" or "val": whose layouts the episodes use (:func:`afa.sim.metaworld.layout_seed`).
        env_cfg: task, camera, image size and render quality.
        out_path: the HDF5 file (written to a temporary name, renamed when complete).
        progress: show a tqdm bar on the console.

    Returns:
        Stats: task, n_episodes (kept), n_tries, success_rate (of the expert), n_frames, seconds,
        frames_per_s (rendered frames, all tries).

    Raises:
        RuntimeError: if no try succeeded. Fewer than ``n_episodes`` successes is logged as a warning and
        recorded in the attributes (``n_episodes`` < ``n_episodes_requested``).
    """
    import h5py

    from afa.sim.metaworld import VisuomotorEnv

    if split not in ("train", "val"):
        raise ValueError(f"demonstrations are made on split 'train' or 'val', not {split!r}")
    n_wanted = cfg.n_episodes if split == "train" else cfg.n_val_episodes
    if n_wanted < 1:
        raise ValueError(f"demos.n_val_episodes is {n_wanted}: no validation demonstrations to make")
    t0 = time.perf_counter()
    with atomic_path(out_path) as tmp, h5py.File(tmp, "w") as f, VisuomotorEnv(env_cfg, masks=True) as env:
        demos_file.create_datasets(f, env_cfg.image_size, cfg.max_steps)
        kept_tries, offsets, n_tries = _collect(f, env, cfg, env_cfg, split, n_wanted, progress)
        if not kept_tries:
            raise RuntimeError(f"the scripted expert failed all {n_tries} tries of {env_cfg.task}")
        if len(kept_tries) < n_wanted:
            log.warning("%s: only %d of %d demos succeeded in %d tries", env_cfg.task, len(kept_tries), n_wanted,
                        n_tries)  # fmt: skip
        demos_file.write_index(
            f,
            offsets,
            kept_tries,
            [layout_seed(env_cfg.task, split, i) for i in kept_tries],
            _file_attrs(cfg, env_cfg, split, len(kept_tries), n_wanted, n_tries),
        )
    seconds = time.perf_counter() - t0
    stats = {
        "task": env_cfg.task,
        "split": split,
        "n_episodes": len(kept_tries),
        "n_tries": n_tries,
        "success_rate": len(kept_tries) / n_tries,
        "n_frames": offsets[-1],
        "seconds": round(seconds, 2),
        "frames_per_s": round(n_tries * cfg.max_steps / seconds, 2),
    }
    log.info("demos %s: %s", env_cfg.task, stats)
    return stats


def _file_attrs(cfg: DemoConfig, env_cfg: EnvConfig, split: str, n_kept: int, n_wanted: int,
                n_tries: int) -> dict[str, Any]:  # fmt: skip
    """The demos file's attributes (its layout: :mod:`afa.io.demos`)."""
    return {
        "task": env_cfg.task,
        "camera": env_cfg.camera,
        "image_size": env_cfg.image_size,
        "shadows": env_cfg.shadows,
        "multisample": env_cfg.multisample,
        "n_episodes": n_kept,
        "n_episodes_requested": n_wanted,
        "split": split,
        "n_tries": n_tries,
        "max_steps": cfg.max_steps,
        "metaworld_version": metadata.version("metaworld"),
        "mujoco_version": metadata.version("mujoco"),
        "config": json.dumps({"demos": asdict(cfg), "env": env_cfg.to_dict()}, sort_keys=True),
        "afa_version": afa.__version__,
    }
