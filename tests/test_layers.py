"""The layering of docs/design.md: stages never import each other, foundations never import stages or parts."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

AFA = Path(__file__).resolve().parents[1] / "afa"
#: One module (or a pair serving one rule) per rule family.
STAGES = {"afa.demos", "afa.features", "afa.train", "afa.evaluate", "afa.frames", "afa.analysis_masks",
          "afa.analysis", "afa.correlations", "afa.analysis_figures", "afa.report", "afa.report_figures", "afa.scenes",
          "afa.lerobot.export", "afa.lerobot.importer", "afa.lerobot.offline", "afa.deploy"}  # fmt: skip
#: Pairs serving one rule (its tables and its figures): the figure module may import the table module.
SAME_RULE = {("afa.analysis_figures", "afa.correlations"), ("afa.report_figures", "afa.report")}
PARTS = {"afa.envs", "afa.policy", "afa.seeds", "afa.rollouts", "afa.sam2_masks", "afa.attention", "afa.lerobot.source"}
FOUNDATIONS = {"afa.io", "afa.config", "afa.codehash", "afa.pvr", "afa.pooling", "afa.stats", "afa.utils"}


def _module(path: Path) -> str:
    rel = path.relative_to(AFA.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m.startswith("afa.")}


def _owner(module: str, groups: set[str]) -> str | None:
    return next((g for g in groups if module == g or module.startswith(g + ".")), None)


MODULES = {_module(p): p for p in AFA.rglob("*.py")}


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m in STAGES))
def test_a_stage_imports_no_other_stage(module):
    bad = {m for m in _imports(MODULES[module]) if (s := _owner(m, STAGES)) and s != module and (module, s) not in SAME_RULE}
    assert not bad, f"{module} imports the stage(s) {sorted(bad)}; move the shared piece down a floor"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _owner(m, FOUNDATIONS)))
def test_a_foundation_imports_no_stage_or_part(module):
    bad = {m for m in _imports(MODULES[module]) if _owner(m, STAGES) or _owner(m, PARTS)}
    assert not bad, f"{module} imports {sorted(bad)}"


def test_every_module_has_a_floor():
    unplaced = [m for m in MODULES if m not in ("afa", "afa.lerobot")
                and not (_owner(m, STAGES) or _owner(m, PARTS) or _owner(m, FOUNDATIONS))]
    assert not unplaced, f"modules outside docs/design.md's layers: {unplaced}"
