"""The layout of docs/design.md: one package per stage family, floors that import only downward, no circles.

- Floor 0, foundations: ``afa.core`` (configs, statistics, utilities, code hashes) and ``afa.io`` (the files
  the stages pass between them). They import nothing else of ``afa``.
- Floor 1, worlds and models: ``afa.sim`` (simulated worlds, demonstrations), ``afa.pvr`` (the PVR zoo and the
  feature cache), ``afa.policy`` (poolings, the policy, training), ``afa.baselines`` (LeRobot's ACT and Diffusion
  Policy). They import floor 0 and not each other.
- Floor 2, the study's later stages: ``afa.evaluation``, ``afa.analysis``, ``afa.report``, ``afa.robots``. They
  import floors 0 and 1 and not each other: they meet through ``afa.io`` artifacts.
- Across families, only a family's public face is imported: a package (its ``__init__``), never one of its
  modules. Inside a family anything goes, except an import circle.
- Inside ``afa.sim``, the tabletop kit ``afa.sim.tabletop`` is a floor below the worlds: it imports no world
  (``afa.sim.so101``, ``afa.sim.kuka``, ``afa.sim.metaworld``; it finds a built-in world by name on first use),
  and no world imports another: they share only what the kit (or ``afa.sim``'s own modules) holds.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

AFA = Path(__file__).resolve().parents[1] / "afa"
FLOORS = {
    "afa.core": 0,
    "afa.io": 0,
    "afa.sim": 1,
    "afa.pvr": 1,
    "afa.policy": 1,
    "afa.baselines": 1,
    "afa.evaluation": 2,
    "afa.analysis": 2,
    "afa.report": 2,
    "afa.robots": 2,
    "afa.doctor": 3,
}
#: The kit every tabletop world builds on, and the worlds (afa.sim's sub-packages other than the kit).
KIT = "afa.sim.tabletop"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60


def _module(path: Path) -> str:
    parts = list(path.relative_to(AFA.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p): p for p in sorted(AFA.rglob("*.py"))}
PACKAGES = {_module(p) for p in AFA.rglob("__init__.py")}


def _imports(path: Path) -> set[str]:
    """The ``afa`` modules a file imports anywhere in it (``from pkg import sub`` names the submodule)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = {f"{node.module}.{a.name}" for a in node.names} & MODULES.keys()
            out |= subs
            if len(subs) < len(node.names):
                out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m.startswith("afa.")}


def _family(module: str) -> str | None:
    return next((f for f in FLOORS if module == f or module.startswith(f + ".")), None)


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != "afa"))
def test_imports_run_down_the_floors_through_public_packages(module):
    fam = _family(module)
    assert fam is not None, f"{module} is in no family of docs/design.md; place it in one of {sorted(FLOORS)}"
    bad = []
    for target in _imports(MODULES[module]):
        tfam = _family(target)
        if tfam is None or tfam == fam:
            continue
        if FLOORS[tfam] > FLOORS[fam] or (FLOORS[tfam] == FLOORS[fam] and FLOORS[fam] > 0):
            bad.append(f"{target} (family {tfam}, floor {FLOORS[tfam]}; {module} is on floor {FLOORS[fam]})")
        elif FLOORS[tfam] > 0 and target not in PACKAGES:
            bad.append(f"{target} (a module of {tfam}: import it from its package instead)")
    assert not bad, f"{module} imports {bad}; move the shared piece down a floor or export it from its package"


WORLDS = sorted(p for p in PACKAGES if p.count(".") == 2 and p.startswith("afa.sim.") and p != KIT)


def _package_of(module: str, packages: list[str]) -> str | None:
    return next((p for p in packages if module == p or module.startswith(p + ".")), None)


def test_the_tabletop_kit_and_its_worlds_are_known():
    assert KIT in PACKAGES and {"afa.sim.so101", "afa.sim.kuka", "afa.sim.metaworld"} <= set(WORLDS)


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _package_of(m, [KIT, *WORLDS])))
def test_the_kit_imports_no_world_and_no_world_another(module):
    own = _package_of(module, [KIT, *WORLDS])
    worlds = {t for t in _imports(MODULES[module]) if _package_of(t, WORLDS) not in (None, own)}
    assert not worlds, (f"{module} imports {sorted(worlds)}: " + ("the kit imports no world" if own == KIT else
                        f"a world imports no other world; move what they share into {KIT}"))


def _graph() -> dict[str, set[str]]:
    return {m: {t for t in _imports(p) if t in MODULES and t != m} for m, p in MODULES.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_known_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle():
    """Counting imports inside functions and under TYPE_CHECKING too: a circle is a circle to a reader."""
    graph = _graph()
    # a package's __init__ re-exports its children; a child importing its own package back is the circle
    assert not _cycles(graph), f"import circles: {_cycles(graph)}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_and_functions_are_short(module):
    path = MODULES[module]
    text = path.read_text()
    n = len(text.splitlines())
    assert n <= MAX_MODULE_LINES, f"{path} has {n} lines (> {MAX_MODULE_LINES}): split it by concept"
    long = [
        f"{node.name} ({node.end_lineno - node.lineno + 1} lines, line {node.lineno})"
        for node in ast.walk(ast.parse(text))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert not long, f"{path}: functions over {MAX_FUNCTION_LINES} lines: {long}"
