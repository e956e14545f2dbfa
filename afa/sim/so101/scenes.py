"""Frames of the twin's evaluation scenes for the attention figure (``reports/fig_attention_twin.pdf``, the
paper's Fig. 6): the expert's trajectory through one scene per domain, a few evenly spaced frames of the
policies' camera, written as a demos file (``images``, ``proprio``, ``actions``, ``episode``, ``step``; task
``so101_twin``) that the feature cache and ``afa.robots.offline.plot_attention_real`` read.

The scene is rollout 0 of the domain at the evaluation seed, the scene of the frame strips, so the figure
and the strips show the same table. A pure function of (domain, seed, rollout, sizes).
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

__all__ = ["scene_frames", "write_scene_frames"]


def scene_frames(domain: str, seed: int, rollout: int, n_frames: int, height: int, width: int,
                 camera: str = "top", max_steps: int = 80) -> dict[str, np.ndarray]:
    """``n_frames`` evenly spaced frames of the expert's episode in the scene (domain, seed, rollout):
    ``images`` uint8 (n, H, W, 3) of ``camera`` (``top``, ``wrist``, or ``both``: (n, H, 2 W, 3), the views
    side by side as the importer places them), ``proprio`` (n, 6) joint positions, ``actions`` (n, 6) the expert's
    targets, ``step`` (n,) their control steps; and ``score``, the expert's score in that scene."""
    from afa.sim.so101 import VIEWS, WORLD
    from afa.sim.so101.env import TwinSim
    from afa.sim.tabletop import run_expert

    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    seen: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    views = VIEWS[camera]

    def grab(s: Any, action: np.ndarray, expert: Any) -> None:
        image = np.concatenate([s.render(c) for c in views], axis=1)
        seen.append((image, s.joints.astype(np.float32), np.asarray(action, np.float32)))

    with TwinSim(height, width) as sim:
        score, _ = run_expert(WORLD, sim, WORLD.sample_layout(domain, seed, rollout), max_steps, grab)
    idx = np.unique(np.linspace(0, len(seen) - 1, n_frames).round().astype(int))
    return {"images": np.stack([seen[i][0] for i in idx]), "proprio": np.stack([seen[i][1] for i in idx]),
            "actions": np.stack([seen[i][2] for i in idx]), "step": idx.astype(np.int32), "score": score}


def write_scene_frames(out_path: str | os.PathLike, domain: str, seed: int, n_frames: int, height: int,
                       width: int, camera: str = "top", task: str = "so101_twin") -> dict[str, Any]:
    """The frames of :func:`scene_frames` (rollout 0) as a demos file at ``out_path`` (written atomically)."""
    import h5py

    import afa
    from afa.io import atomic_path
    from afa.io import demos as demos_file
    from afa.sim.so101 import CAMERA_KEYS, VIEWS

    fr = scene_frames(domain, seed, 0, n_frames, height, width, camera)
    n, k = len(fr["images"]), len(VIEWS[camera])
    with atomic_path(out_path) as tmp, h5py.File(tmp, "w") as f:
        img, _ = demos_file.create_image_datasets(f, n, (height, k * width), masks=False)
        img[...] = fr["images"]
        demos_file.write_frame_arrays(f, fr["proprio"], fr["actions"], np.zeros(n, np.int32), fr["step"])
        f.attrs.update({"task": task, "source": "twin_scenes", "split": domain,
                        "camera": ",".join(CAMERA_KEYS[c] for c in VIEWS[camera]), "views": k,
                        "image_size": np.asarray([height, k * width], np.int64), "n_episodes": 1,
                        "scene": json.dumps({"domain": domain, "seed": seed, "rollout": 0}),
                        "afa_version": afa.__version__})
    return {"domain": domain, "frames": n, "expert_score": fr["score"]}
