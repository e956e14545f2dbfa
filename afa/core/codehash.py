"""Hashes of the ``afa`` code a workflow job runs, so that a code change reruns the jobs it changes.

Snakemake tracks a script rule by its script file only, and the scripts are thin shims. Each rule therefore
passes ``code_hash(...)`` as a ``params`` entry: Snakemake records it and reruns the job (and everything
downstream) when it changes. The hash covers the job's script and every ``afa`` module reachable from the
script's ``afa`` imports (imports inside functions included, parent packages included), each hashed as its
parsed syntax tree without docstrings: comments, blank lines, formatting and docstrings change nothing.

Poolings: ``afa/policy/pooling/__init__.py`` imports every pooling module, so every job that builds a policy would
depend on every pooling. ``code_hash(..., pooling_module=m)`` keeps only the pooling module ``m`` (and what it
imports) of ``afa.policy.pooling``'s own pooling files: editing one pooling reruns that pooling's policies only.

Torch-free (standard library only): the workflow imports it at start-up.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
from functools import cache
from pathlib import Path

PACKAGE = "afa"
POOLING_PACKAGE = "afa.policy.pooling"
# Modules of afa.policy.pooling shared by every pooling (registry, base class); the others are one pooling each.
POOLING_SHARED = frozenset({"afa.policy.pooling", "afa.policy.pooling.base"})
#: ``pooling_module`` of jobs that build no pooling (the LeRobot baselines): no one-pooling module counts.
NO_POOLING = ""


def package_dir() -> Path:
    """The folder of the ``afa`` package that this interpreter imports (the code the jobs run)."""
    return Path(__file__).resolve().parents[1]


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                if isinstance(body[0].value.value, str):
                    node.body = body[1:] or [ast.Pass()]
    return tree


def normalized_code(path: Path) -> str:
    """The syntax tree of a Python file without docstrings, positions or comments (``ast.dump``)."""
    return ast.dump(_strip_docstrings(ast.parse(Path(path).read_text(), filename=str(path))))


class CodeGraph:
    """The ``afa`` modules under one package folder and the ``afa`` modules each one imports."""

    def __init__(self, root: Path | None = None):
        self.root = Path(root) if root is not None else package_dir()
        self.files: dict[str, Path] = {}
        self._imports: dict[str, frozenset[str]] = {}
        self._code: dict[str, str] = {}
        for path in sorted(self.root.rglob("*.py")):
            parts = list(path.relative_to(self.root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            self.files[".".join([PACKAGE, *parts])] = path

    def _resolve(self, name: str) -> list[str]:
        """A dotted name imported from somewhere: the existing module it names and its parent packages."""
        found = []
        parts = name.split(".")
        for i in range(1, len(parts) + 1):
            mod = ".".join(parts[:i])
            if mod in self.files:
                found.append(mod)
        return found

    def imports_of_file(self, path: Path, module: str | None = None) -> set[str]:
        """The ``afa`` modules a file imports (anywhere in it), with their parent packages."""
        return self._imports_in(ast.parse(Path(path).read_text(), filename=str(path)), path, module)

    def _imports_in(self, tree: ast.AST, path: Path, module: str | None) -> set[str]:
        is_pkg = Path(path).name == "__init__.py"
        out: set[str] = set()
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level and module is not None:
                    pkg = module.split(".")
                    pkg = pkg if is_pkg else pkg[:-1]
                    pkg = pkg[: len(pkg) - (node.level - 1)]
                    base = ".".join([*pkg, base] if base else pkg)
                names = [base] + [f"{base}.{a.name}" for a in node.names]
            for name in names:
                if name == PACKAGE or name.startswith(PACKAGE + "."):
                    out.update(self._resolve(name))
        return out

    def _load(self, module: str) -> None:
        """Parse a module once for both its imports and its normalised code (the docstrings go after the imports)."""
        path = self.files[module]
        tree = ast.parse(path.read_text(), filename=str(path))
        self._imports[module] = frozenset(self._imports_in(tree, path, module) - {module})
        self._code[module] = ast.dump(_strip_docstrings(tree))

    def imports(self, module: str) -> frozenset[str]:
        if module not in self._imports:
            self._load(module)
        return self._imports[module]

    def closure(self, start: set[str], skip: frozenset[str] = frozenset()) -> set[str]:
        """Every module reachable from ``start`` through imports, not walking into ``skip``."""
        seen: set[str] = set()
        todo = [m for m in start if m not in skip]
        while todo:
            mod = todo.pop()
            if mod in seen:
                continue
            seen.add(mod)
            todo.extend(m for m in self.imports(mod) if m not in seen and m not in skip)
        return seen

    def pooling_modules(self) -> frozenset[str]:
        """The one-pooling modules of ``afa.policy.pooling`` (all but its registry and base class)."""
        prefix = POOLING_PACKAGE + "."
        return frozenset(
            m for m in self.files if m.startswith(prefix) and "." not in m[len(prefix):] and m not in POOLING_SHARED
        )

    def job_modules(self, script: Path, pooling_module: str | None = None) -> set[str]:
        """The ``afa`` modules a workflow script's job runs; with ``pooling_module``, of one pooling only."""
        start = self.imports_of_file(script)
        if pooling_module is None:
            return self.closure(start)
        others = self.pooling_modules() - {pooling_module}
        mods = self.closure(start, skip=others)
        if pooling_module in self.files:
            mods |= self.closure({pooling_module}, skip=others)
        return mods

    def module_code(self, module: str) -> str:
        if module not in self._code:
            self._load(module)
        return self._code[module]


def code_hash(script: str | Path, pooling_module: str | None = None, root: Path | None = None) -> str:
    """sha256 (16 hex digits) of a script and the ``afa`` code its job runs, blind to comments and docstrings.

    Args:
        script: the workflow script the rule runs.
        pooling_module: for jobs of one pooling, the module that defines it (e.g. ``afa.policy.pooling.afa``);
            ``NO_POOLING`` for jobs that build none.
        root: the ``afa`` package folder (default: the one this interpreter imports).
    Returns:
        16 hex digits; equal whenever the code differs only in comments, formatting or docstrings.
    """
    folder = Path(root).resolve() if root is not None else package_dir()
    files = sorted(folder.rglob("*.py"))
    stamp = tuple((str(f), *_stat_key(f)) for f in files)
    key = hashlib.sha256(json.dumps([str(Path(script).resolve()), _stat_key(Path(script)), pooling_module, stamp,
                                     _stat_key(Path(__file__))]).encode()).hexdigest()  # fmt: skip
    cached = _disk_cache().get(key)
    if cached is not None:
        return cached
    value = _compute(script, pooling_module, _graph(str(folder), stamp))
    _store(key, value)
    return value


def _compute(script: str | Path, pooling_module: str | None, graph: CodeGraph) -> str:
    digest = hashlib.sha256(normalized_code(Path(script)).encode())
    for mod in sorted(graph.job_modules(Path(script), pooling_module)):
        digest.update(f"\0{mod}\0".encode())
        digest.update(graph.module_code(mod).encode())
    return digest.hexdigest()[:16]


@cache
def _graph(root: str, stamp: tuple) -> CodeGraph:
    return CodeGraph(Path(root))  # parsed once per state of the files, re-parsed after an edit


# The hashes already computed, on disk: every parse of the workflow (a dry run, each cluster job's own
# Snakemake) would otherwise parse every afa module again. An entry is keyed by the script and the state of
# every file, this one's too: (inode, size, mtime, ctime) like git's index, so an edit always misses, even one
# that keeps the size and puts the mtime back (the ctime cannot be put back). A missing, broken or unwritable
# cache file only costs the parse.
CACHE_ENTRIES = 2000


def _stat_key(path: Path) -> tuple[int, int, int, int]:
    st = path.stat()
    return st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns


def cache_file() -> Path:
    """``$AFA_CODEHASH_CACHE``, else ``$XDG_CACHE_HOME/afa/codehash.json`` (``~/.cache`` by default)."""
    if os.environ.get("AFA_CODEHASH_CACHE"):
        return Path(os.environ["AFA_CODEHASH_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "afa" / "codehash.json"


_LOADED: dict[str, dict[str, str]] = {}


def _disk_cache() -> dict[str, str]:
    path = str(cache_file())
    if path not in _LOADED:
        try:
            entries = json.loads(Path(path).read_text())
            _LOADED[path] = entries if isinstance(entries, dict) else {}
        except (OSError, ValueError):
            _LOADED[path] = {}
    return _LOADED[path]


def _store(key: str, value: str) -> None:
    """Add an entry and write the file whole under a temporary name, then rename it (concurrent parses
    may each lose the other's new entries, never read half a file)."""
    entries = _disk_cache()
    entries[key] = value
    while len(entries) > CACHE_ENTRIES:
        entries.pop(next(iter(entries)))  # the oldest first
    path = cache_file()
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(entries))
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
