"""The workflow's parse-time table of worlds (workflow/rules/worlds.smk, WORLDS) says what each world's own
description says (afa.sim.tabletop.get_world): dataset name, cameras, fps."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from afa.sim.tabletop import get_world

SMK = Path(__file__).resolve().parents[3] / "workflow" / "rules" / "worlds.smk"


def _worlds_table() -> dict:
    tree = ast.parse(SMK.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and [t.id for t in node.targets if isinstance(t, ast.Name)] == ["WORLDS"]:
            return ast.literal_eval(node.value)
    raise AssertionError(f"{SMK} has no WORLDS = {{...}} literal")


@pytest.mark.parametrize("name", ["twin", "kuka"])
def test_the_rules_table_matches_the_world_description(name):
    entry, world = _worlds_table()[name], get_world(name)
    assert entry["dataset"] == world.dataset
    assert tuple(entry["cameras"]) == tuple(world.cameras)
    assert entry["fps"] == world.fps
