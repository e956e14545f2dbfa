"""Stages ``fig_scenes`` and ``textures``: the paper's Fig. 3 for every domain, with masks, and a texture sheet.

``draw_scenes`` shows, per task, the in-domain frame and ``n_per_domain`` scenes of every other domain:
scene ``r`` is ``afa.sim.metaworld.perturb.sample_scene(domain, task, seed, r)`` on the evaluation layout
``afa.sim.metaworld.eval_layout_index(seed, r)``: the very first frame of evaluation rollout ``r`` of the
policies trained with ``seed`` (0 by default). Under
each frame the simulator's robot / object / scene mask, with distractor pixels (labelled scene) marked.
Two rows at the bottom sweep the lights over the paper's position range, once as MetaWorld's directional
lights (only the shadows move) and once as the lighting domain's spot lights.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence

import numpy as np

from afa.io import atomic_path
from afa.sim.metaworld import EnvConfig

__all__ = ["draw_scenes", "light_position_sweep", "texture_contact_sheet", "MASK_COLOURS", "overlay_mask",
           "DISTRACTOR_COLOUR", "SWEEP_POSITIONS"]  # fmt: skip

log = logging.getLogger("afa")

#: RGB of the mask labels in figures: scene, robot, object.
MASK_COLOURS = np.array([[40, 40, 40], [50, 110, 230], [60, 200, 90]], dtype=np.uint8)
#: RGB of distractor pixels in figures (label "scene" in the masks, marked on top of it).
DISTRACTOR_COLOUR = np.array([230, 60, 200], dtype=np.uint8)
#: Light positions of the sweep (all three lights at one point), across the paper's range.
SWEEP_POSITIONS: tuple[tuple[float, float, float], ...] = (
    (-2.0, -2.0, 1.0), (2.0, -2.0, 1.0), (0.0, 2.0, 3.0), (0.0, 0.6, 0.5), (-1.5, 0.5, 2.0),
)  # fmt: skip


def overlay_mask(
    image: np.ndarray, mask: np.ndarray, alpha: float = 0.6, distractors: np.ndarray | None = None
) -> np.ndarray:
    """Blend the label colours (and ``DISTRACTOR_COLOUR`` where ``distractors``) over an image; (H, W, 3) uint8."""
    colours = MASK_COLOURS[mask].astype(np.float64)
    if distractors is not None:
        colours[distractors] = DISTRACTOR_COLOUR
    out = (1 - alpha) * image.astype(np.float64) + alpha * colours
    return out.clip(0, 255).astype(np.uint8)


def _title(scene) -> str:
    if scene.domain == "id":
        return "in-domain"
    if scene.domain == "texture":
        return f"texture: {scene.texture}"
    if scene.domain == "distractors":
        return f"distractors ({len(scene.distractors)})"
    if scene.domain == "camera":
        dx, dy, dz, pan, tilt, roll = scene.camera
        return f"camera {100 * max(abs(dx), abs(dy), abs(dz)):.1f} cm, {max(abs(pan), abs(tilt), abs(roll)):.1f}°"
    if scene.domain == "combined":
        return f"combined: {scene.texture}"
    return f"{scene.domain} {scene.rollout}"


def _frames(
    cfg: EnvConfig, domains: Sequence[str], n_per_domain: int, seed: int
) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    from afa.sim.metaworld import VisuomotorEnv, eval_layout_index
    from afa.sim.metaworld.perturb import sample_scene

    scenes = [sample_scene(d, cfg.task, seed, r) for d in domains for r in range(1 if d == "id" else n_per_domain)]
    out = []
    with VisuomotorEnv(cfg) as env:
        for scene in scenes:
            env.apply_scene(scene)
            # the layout of rollout r of this seed, as evaluation draws it (distractors are placed for it)
            env.reset("eval", eval_layout_index(seed, scene.rollout))
            image, mask, dmask = env.render_with_masks()
            env.restore_scene()
            out.append((_title(scene), image, mask, dmask))
    return out


def light_position_sweep(cfg: EnvConfig, seed: int = 0) -> dict[str, list[np.ndarray]]:
    """Frames of lighting scene 0 with all lights moved to each of ``SWEEP_POSITIONS``.

    Returns ``{"directional": [...], "spot": [...]}``: MetaWorld's own directional lights, then the
    lighting domain's spot lights; colours and directions are the scene's in both.
    """
    from dataclasses import replace

    from afa.sim.metaworld import VisuomotorEnv, eval_layout_index
    from afa.sim.metaworld.perturb import sample_scene

    scene = sample_scene("lighting", cfg.task, seed, 0)
    out: dict[str, list[np.ndarray]] = {"directional": [], "spot": []}
    with VisuomotorEnv(cfg) as env:
        env.reset("eval", eval_layout_index(seed, 0))
        for kind in out:
            for p in SWEEP_POSITIONS:
                env.apply_scene(replace(scene, light_pos=(p, p, p)))
                if kind == "directional":
                    env.model.light_directional[:3] = 1
                out[kind].append(env.render())
            env.restore_scene()
    return out


def _scene_args(env_cfgs: EnvConfig | Sequence[EnvConfig], domains: Sequence[str] | None,
                n_per_domain: int) -> tuple[list[EnvConfig], list[str]]:  # fmt: skip
    """The task configs and domains of :func:`draw_scenes`, checked."""
    from afa.sim.metaworld.perturb import DOMAINS

    cfgs = [env_cfgs] if isinstance(env_cfgs, EnvConfig) else list(env_cfgs)
    if not cfgs:
        raise ValueError("draw_scenes needs at least one EnvConfig")
    domains = list(DOMAINS if domains is None else domains)
    bad = [d for d in domains if d not in DOMAINS]
    if bad or not domains:
        raise ValueError(f"domains must be a non-empty subset of {list(DOMAINS)}, got {domains}")
    if n_per_domain < 1:
        raise ValueError(f"n_per_domain must be >= 1, got {n_per_domain}")
    return cfgs, domains


def _draw_task_rows(tops: Sequence, bottoms: Sequence, cfg: EnvConfig, domains: list[str], n_per_domain: int,
                    seed: int) -> None:  # fmt: skip
    """One task's two rows: its scenes of every domain, and under each the simulator mask."""
    log.info("fig_scenes: rendering %s", cfg.task)
    for j, (title, image, mask, dmask) in enumerate(_frames(cfg, domains, n_per_domain, seed)):
        top, bottom = tops[j], bottoms[j]
        top.imshow(image)
        top.set_title(title, fontsize=7)
        bottom.imshow(overlay_mask(image, mask, distractors=dmask))
    tops[0].text(-0.08, 0.5, cfg.task, fontsize=8, rotation=90, va="center", ha="right",
                 transform=tops[0].transAxes)  # fmt: skip
    bottoms[0].text(-0.08, 0.5, "simulator mask", fontsize=7, rotation=90, va="center", ha="right",
                    transform=bottoms[0].transAxes)  # fmt: skip


def _draw_sweep_rows(rows: Sequence, cfg: EnvConfig, seed: int) -> None:
    """The light-position sweep of one task: a row of directional lights, a row of spot lights."""
    log.info("fig_scenes: light-position sweep on %s", cfg.task)
    sweep = light_position_sweep(cfg, seed)
    for k, (kind, frames) in enumerate(sweep.items()):
        axes = rows[k]
        ref = frames[0].astype(int)
        for j, (p, frame) in enumerate(zip(SWEEP_POSITIONS, frames)):
            ax = axes[j]
            ax.imshow(frame)
            mad = np.abs(frame.astype(int) - ref).mean()
            ax.set_title(f"{kind} lights at {p}\n|diff| to first {mad:.1f}", fontsize=6)
        axes[0].text(-0.08, 0.5, f"{kind} lights", fontsize=7, rotation=90, va="center", ha="right",
                     transform=axes[0].transAxes)  # fmt: skip


def _mask_legend(fig) -> None:
    """The legend of the mask colours, at the bottom of the figure."""
    from matplotlib.patches import Patch

    handles = [
        Patch(color=MASK_COLOURS[i] / 255, label=name) for i, name in enumerate(("scene", "robot", "object"))
    ] + [Patch(color=DISTRACTOR_COLOUR / 255, label="distractor (labelled scene)")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)


def draw_scenes(
    env_cfgs: EnvConfig | Sequence[EnvConfig],
    out_pdf: str | os.PathLike,
    n_per_domain: int = 2,
    domains: Sequence[str] | None = None,
    seed: int = 0,
    light_sweep: bool = True,
) -> None:
    """Draw the scene grid (Fig. 3) with a mask row under every task's frames.

    Args:
        env_cfgs: one EnvConfig per task (a single one is accepted too).
        out_pdf: output figure (format from the extension; written atomically).
        n_per_domain: scenes per perturbed domain (rollouts 0..n-1); the in-domain scene is shown once.
        domains: domains to show (default every domain of ``afa.sim.metaworld.perturb.DOMAINS``).
        seed: the training seed whose evaluation scenes are shown.
        light_sweep: add the light-position sweep of the first task (directional vs spot lights).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfgs, domains = _scene_args(env_cfgs, domains, n_per_domain)
    ncol = max(sum(1 if d == "id" else n_per_domain for d in domains), len(SWEEP_POSITIONS) if light_sweep else 1)
    nrow = 2 * len(cfgs) + (2 if light_sweep else 0)
    fig, axes = plt.subplots(nrow, ncol, figsize=(1.8 * ncol, 1.85 * nrow + 0.3), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for t, cfg in enumerate(cfgs):
        _draw_task_rows(axes[2 * t], axes[2 * t + 1], cfg, domains, n_per_domain, seed)
    if light_sweep:
        _draw_sweep_rows(axes[2 * len(cfgs) :], cfgs[0], seed)
    _mask_legend(fig)
    fig.suptitle("Fig. 3 (extended): scenes of every evaluation domain", fontsize=9)
    fig.tight_layout(rect=(0, 0.03, 1, 0.98))
    with atomic_path(out_pdf) as tmp:
        fig.savefig(tmp, dpi=200)
    plt.close(fig)


def texture_contact_sheet(out_png: str | os.PathLike, size: int = 128, ncol: int = 6) -> None:
    """All 30 table textures with their names, groups and licences in one image."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from afa.sim.metaworld.textures import TEXTURES, make_texture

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
