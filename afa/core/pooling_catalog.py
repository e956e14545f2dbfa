"""The registered poolings' facts read from their source files, without importing them (no torch).

The workflow checks the config's poolings and their ``pooling_params`` while the Snakefile is parsed, and
keys each job's code hash on the module that defines its pooling. Importing ``afa.policy.pooling`` for that
costs every ``snakemake`` call a torch import (seconds); this module reads the same facts from the
package's files with :mod:`ast`: each class decorated ``@register_pooling("name")``, the module it is in,
its ``attention_source`` and its constructor's keyword arguments (both inherited through base classes of
the package where a class does not set them). ``tests/core/test_pooling_catalog.py`` checks it against the
live registry for every pooling, so the two cannot drift apart.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["PoolingFacts", "pooling_catalog", "pooling_facts", "check_pooling_params", "POOLING_DIR"]

#: The pooling package's folder (``afa/policy/pooling``).
POOLING_DIR = Path(__file__).resolve().parents[1] / "policy" / "pooling"
_PACKAGE = "afa.policy.pooling"
_FIXED_ARGS = ("self", "in_features", "grid")


@dataclass(frozen=True)
class PoolingFacts:
    """What the workflow needs of one registered pooling."""

    name: str
    module: str  # e.g. afa.policy.pooling.afa
    class_name: str
    attention_source: str
    params: tuple[str, ...]  # the constructor's keyword arguments past (in_features, grid)


@dataclass
class _Class:
    module: str
    bases: list[str]
    attention_source: str | None
    init_args: tuple[str, ...] | None
    registered_as: str | None


def _registered_name(node: ast.ClassDef) -> str | None:
    for dec in node.decorator_list:
        if (
            isinstance(dec, ast.Call)
            and getattr(dec.func, "id", getattr(dec.func, "attr", None)) == "register_pooling"
            and dec.args
            and isinstance(dec.args[0], ast.Constant)
        ):
            return str(dec.args[0].value)
    return None


def _class_facts(node: ast.ClassDef, module: str) -> _Class:
    source, init = None, None
    for item in node.body:
        targets = (
            [t.id for t in item.targets if isinstance(t, ast.Name)]
            if isinstance(item, ast.Assign)
            else [item.target.id]
            if isinstance(item, ast.AnnAssign)
            and isinstance(item.target, ast.Name)
            and item.value is not None
            else []
        )
        if "attention_source" in targets and isinstance(item.value, ast.Constant):
            source = str(item.value.value)
        if isinstance(item, ast.FunctionDef) and item.name == "__init__":
            a = item.args
            init = tuple(x.arg for x in [*a.posonlyargs, *a.args, *a.kwonlyargs])
    bases = [b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases]
    return _Class(module, bases, source, init, _registered_name(node))


def _inherited(classes: dict[str, _Class], name: str, field: str) -> Any:
    """A class's ``field``, or its first base's (within the package) that sets it."""
    seen: set[str] = set()
    todo = [name]
    while todo:
        cur = todo.pop(0)
        if cur in seen or cur not in classes:
            continue
        seen.add(cur)
        value = getattr(classes[cur], field)
        if value is not None:
            return value
        todo.extend(classes[cur].bases)
    return None


def _catalog(folder: str) -> tuple[dict[str, PoolingFacts], dict[str, str]]:
    stats = [(p.name, p.stat()) for p in sorted(Path(folder).glob("*.py"))]
    files = tuple((name, st.st_mtime_ns, st.st_size) for name, st in stats)
    return _parse(folder, files)  # parsed again only when a file changes


@lru_cache(maxsize=8)
def _parse(
    folder: str, files: tuple[tuple[str, int, int], ...]
) -> tuple[dict[str, PoolingFacts], dict[str, str]]:
    classes: dict[str, _Class] = {}
    aliases: dict[str, str] = {}
    for path in (Path(folder) / name for name, _, _ in files):
        module = _PACKAGE if path.stem == "__init__" else f"{_PACKAGE}.{path.stem}"
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in tree.body:
            if isinstance(node, ast.ClassDef):
                classes[node.name] = _class_facts(node, module)
            elif (
                path.stem == "base"
                and isinstance(node, ast.Assign)
                and any(getattr(t, "id", None) == "_ALIASES" for t in node.targets)
            ):
                aliases = dict(ast.literal_eval(node.value))
    out: dict[str, PoolingFacts] = {}
    for cls_name, cls in classes.items():
        if cls.registered_as is None:
            continue
        if cls.registered_as in out:
            raise ValueError(
                f"pooling {cls.registered_as!r} is registered twice ({out[cls.registered_as].class_name}, {cls_name})"
            )
        init = _inherited(classes, cls_name, "init_args") or ()
        out[cls.registered_as] = PoolingFacts(
            name=cls.registered_as,
            module=cls.module,
            class_name=cls_name,
            attention_source=_inherited(classes, cls_name, "attention_source") or "none",
            params=tuple(a for a in init if a not in _FIXED_ARGS),
        )
    return out, aliases


def pooling_catalog(folder: str | Path = POOLING_DIR) -> dict[str, PoolingFacts]:
    """Every registered pooling's facts, by name (read from ``folder``'s source files, nothing imported)."""
    return dict(_catalog(str(folder))[0])


def pooling_facts(name: str, folder: str | Path = POOLING_DIR) -> PoolingFacts:
    """One pooling's facts; old names (``pvr``) map to their new ones, as in ``afa.policy.pooling.get_pooling``.

    Raises:
        ValueError: unknown name, with the same message as the registry (it lists the known poolings).
    """
    catalog, aliases = _catalog(str(folder))
    name = aliases.get(name, name)
    if name not in catalog:
        raise ValueError(f"unknown pooling {name!r}; known poolings: {', '.join(sorted(catalog))}")
    return catalog[name]


def check_pooling_params(name: str, params: dict[str, Any], folder: str | Path = POOLING_DIR) -> None:
    """Raise ValueError unless ``params`` are keyword arguments of pooling ``name``'s constructor (as
    ``afa.policy.pooling.check_params``, with the same message)."""
    facts = pooling_facts(name, folder)
    unknown = sorted(set(params) - set(facts.params))
    if unknown:
        raise ValueError(
            f"pooling_params.{name}: unknown argument(s) {unknown}; {facts.class_name} takes {list(facts.params)}"
        )
