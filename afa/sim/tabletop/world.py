"""A tabletop world's description, and the registry of worlds.

A world (the SO-101 pick and place, the KUKA pushing twin, a third arm) is one ``World``: plain facts (its
name, joints, cameras, fps, task string, robot type, mask labels, result columns, the paper's numbers) and
factories for what is its own (its simulator, its expert, its layouts). The recorder, the LeRobot robot
class, the rollout loop, the table and the rules read everything else from it.

``name`` is the one name of the world everywhere: its config section (``twin:``, ``kuka:``), the ``{world}``
wildcard and its results folder (``results/{world}/``). ``get_world(name)`` imports a built-in world's package
on first use; ``register_world`` adds another (a test's, a plug-in's).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["World", "register_world", "get_world", "list_worlds", "BUILTIN_WORLDS"]

#: Built-in worlds: name -> the package whose ``WORLD`` describes it (imported on first use).
BUILTIN_WORLDS = {"twin": "afa.sim.so101", "kuka": "afa.sim.kuka"}
_REGISTRY: dict[str, World] = {}


@dataclass(frozen=True)
class World:
    """What a tabletop world is (see the module docstring).

    Args:
        name: config section, wildcard value and results folder.
        dataset: the recording's dataset name (``results/{name}/{dataset}/``, the ``{real}`` wildcard).
        title: how tables and captions name the task.
        joints: the controlled joints, in the action's order (LeRobot names them ``{joint}.pos``).
        cameras: the cameras, the first one the masks' and frame strips' camera.
        task: the task string every recorded frame carries.
        robot_type: LeRobot's ``robot_type`` of the recording.
        mask_labels: the fine mask labels {0: "scene", 1: "robot", 2.., the task's objects, then "distractor"}.
        object_labels: the fine labels that are the "object" (2) of the coarse masks.
        make_sim: ``(height, width) -> simulator`` (an ``afa.sim.tabletop.TabletopSim``).
        make_expert: ``sim -> expert`` with ``act()`` (the next targets) and ``done``.
        sample_layout: ``(domain, seed, rollout) -> layout``.
        result_columns: the rollout CSV's columns after ``score``, from ``row(result)``.
        row: the simulator's ``result()`` -> those columns' values.
        noise_joints: how many of the joints the recorder's ``noise_deg`` perturbs (the arm, not a gripper).
        demo_max_steps / max_steps: an expert demonstration's and a policy rollout's step limit (defaults).
        paper: the paper's Table II cells {(pooling, "id" | "ood"): success in %}.
        caption: the table's first sentence (what is scored, n); ``paper_note`` its last (the paper's set-up).
        table_extras: ``rows of one cell -> {column: value}``, the world's own table columns.
    """

    name: str
    dataset: str
    title: str
    joints: tuple[str, ...]
    cameras: tuple[str, ...]
    task: str
    robot_type: str
    mask_labels: Mapping[int, str]
    make_sim: Callable[[int, int], Any]
    make_expert: Callable[[Any], Any]
    sample_layout: Callable[[str, int, int], Any]
    result_columns: tuple[str, ...] = ()
    row: Callable[[dict[str, Any]], dict[str, Any]] = field(default=lambda result: {})
    object_labels: tuple[int, ...] = (2, 3)
    noise_joints: int | None = None
    fps: int = 10
    demo_seed: int = 1000
    demo_max_steps: int = 80
    max_steps: int = 60
    settle_steps: int = 3
    strip_every: int = 6
    paper: Mapping[tuple[str, str], float] = field(default_factory=dict)
    caption: str = ""
    paper_note: str = ""
    table_extras: Callable[[Any], dict[str, Any]] = field(default=lambda grp: {})

    @property
    def camera_keys(self) -> dict[str, str]:
        """camera -> its LeRobot feature key (``observation.images.{camera}``)."""
        return {c: f"observation.images.{c}" for c in self.cameras}

    @property
    def views(self) -> dict[str, tuple[str, ...]]:
        """``{world}.camera`` -> the cameras a policy sees, in the order their views are placed side by side."""
        return {**{c: (c,) for c in self.cameras}, "both": tuple(self.cameras)}

    @property
    def columns(self) -> tuple[str, ...]:
        """The rollout CSV's columns."""
        return ("pvr", "pooling", "seed", "domain", "rollout", "score", *self.result_columns, "steps")


def register_world(world: World) -> World:
    """Add ``world`` to the registry; a second world of the same name raises."""
    if world.name in _REGISTRY and _REGISTRY[world.name] is not world:
        raise ValueError(f"a world named {world.name!r} is registered already")
    _REGISTRY[world.name] = world
    return world


def get_world(name: str) -> World:
    """The world called ``name`` (a built-in world's package is imported on first use)."""
    if name not in _REGISTRY and name in BUILTIN_WORLDS:
        importlib.import_module(BUILTIN_WORLDS[name])
    if name not in _REGISTRY:
        raise ValueError(f"unknown world {name!r}; worlds: {', '.join(list_worlds())}")
    return _REGISTRY[name]


def list_worlds() -> list[str]:
    return sorted(set(_REGISTRY) | set(BUILTIN_WORLDS))
