"""Stages ``fig_scenes`` and ``textures``: the paper's Fig. 3 with simulator masks, and a texture sheet.

``draw_scenes`` shows, per task, the in-domain frame, ``n_lighting`` lighting scenes and ``n_texture``
texture scenes (``afa.envs.perturb.sample_scene(domain, i)``, the very scenes rollout ``i`` is evaluated
on) of the first evaluation layout, and under each frame the simulator's robot / object / scene mask.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence

import numpy as np

from afa.envs import EnvConfig
from afa.io import atomic_path

__all__ = ["draw_scenes", "texture_contact_sheet", "MASK_COLOURS", "overlay_mask"]

log = logging.getLogger("afa")

#: RGB of the mask labels in figures: scene, robot, object.
MASK_COLOURS = np.array([[40, 40, 40], [50, 110, 230], [60, 200, 90]], dtype=np.uint8)


def overlay_mask(image: np.ndarray, mask: np.ndarray, alpha: float = 0.6) -> np.ndarray:
    """Blend the label colours over a (dimmed) image; (H, W, 3) uint8."""
    colours = MASK_COLOURS[mask].astype(np.float64)
    out = (1 - alpha) * image.astype(np.float64) + alpha * colours
    return out.clip(0, 255).astype(np.uint8)


def _frames(cfg: EnvConfig, n_lighting: int, n_texture: int) -> list[tuple[str, np.ndarray, np.ndarray]]:
    from afa.envs import VisuomotorEnv
    from afa.envs.perturb import sample_scene

    scenes = [sample_scene("id", 0)]
    scenes += [sample_scene("lighting", i) for i in range(n_lighting)]
    scenes += [sample_scene("texture", i) for i in range(n_texture)]
    out = []
    with VisuomotorEnv(cfg) as env:
        env.reset("eval", 0)
        for scene in scenes:
            env.apply_scene(scene)
            image, mask = env.render_with_mask()
            env.restore_scene()
            title = (
                "in-domain"
                if scene.domain == "id"
                else (
                    f"lighting {scene.index}" if scene.domain == "lighting" else f"texture: {scene.texture}"
                )
            )
            out.append((title, image, mask))
    return out


def draw_scenes(
    env_cfgs: EnvConfig | Sequence[EnvConfig],
    out_pdf: str | os.PathLike,
    n_lighting: int = 3,
    n_texture: int = 3,
) -> None:
    """Draw the scene grid (Fig. 3) with a mask row under every task's frames.

    Args:
        env_cfgs: one EnvConfig per task (a single one is accepted too).
        out_pdf: output figure (format from the extension; written atomically).
        n_lighting: lighting scenes per task (indices 0..n-1).
        n_texture: texture scenes per task (indices 0..n-1).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfgs = [env_cfgs] if isinstance(env_cfgs, EnvConfig) else list(env_cfgs)
    if not cfgs:
        raise ValueError("draw_scenes needs at least one EnvConfig")
    ncol = 1 + n_lighting + n_texture
    fig, axes = plt.subplots(2 * len(cfgs), ncol, figsize=(1.8 * ncol, 3.7 * len(cfgs)), squeeze=False)
    for t, cfg in enumerate(cfgs):
        log.info("fig_scenes: rendering %s", cfg.task)
        for j, (title, image, mask) in enumerate(_frames(cfg, n_lighting, n_texture)):
            top, bottom = axes[2 * t, j], axes[2 * t + 1, j]
            top.imshow(image)
            top.set_title(title, fontsize=7)
            bottom.imshow(overlay_mask(image, mask))
            for ax in (top, bottom):
                ax.set_xticks([])
                ax.set_yticks([])
        axes[2 * t, 0].set_ylabel(cfg.task, fontsize=8)
        axes[2 * t + 1, 0].set_ylabel("simulator mask", fontsize=7)
    handles = [
        matplotlib.patches.Patch(color=MASK_COLOURS[i] / 255, label=name)
        for i, name in enumerate(("scene", "robot", "object"))
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp, dpi=200)
    plt.close(fig)


def texture_contact_sheet(out_png: str | os.PathLike, size: int = 128, ncol: int = 6) -> None:
    """All 30 table textures with their names, groups and licences in one image."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from afa.envs.textures import TEXTURES, make_texture

    names = list(TEXTURES)
    nrow = -(-len(names) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(1.9 * ncol, 2.1 * nrow), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, name in zip(axes.flat, names):
        spec = TEXTURES[name]
        ax.imshow(make_texture(name, size))
        ax.set_title(f"{name}\n{spec.group}, {spec.licence}", fontsize=7)
    fig.tight_layout()
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
