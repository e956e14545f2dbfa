"""Every path (``afa/...``, ``tests/...``, ``bench/...``, ``workflow/...``, ``config/...``, ``resources/...``,
``tools/...``, ``docs/...``) and ``python -m afa...`` module that README.md and the documentation site's pages
(docs/, and the files they include) name exists; so do the site's links between pages, the files its snippets
include and the modules its API pages render (``::: afa.x``)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATH = re.compile(r"(?<![\w./-])(?:afa|tests|bench|workflow|config|resources|tools|docs)/[\w./-]*\w")
MODULE = re.compile(r"python -m (afa[\w.]*)")
DOTTED = re.compile(r"`(afa(?:\.\w+)+)")
API = re.compile(r"^::: (afa[\w.]*)", re.M)  # mkdocstrings: a module rendered from its docstrings
SNIPPET = re.compile(r'^--8<-- "([^":]+)', re.M)  # pymdownx.snippets: a file included into a page
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")  # a Markdown link's target, without its anchor

_PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md")), ROOT / "bench" / "README.md"]
_INCLUDED = [ROOT / m for d in _PAGES for m in SNIPPET.findall(d.read_text()) if (ROOT / m).is_file()]
DOCS = list(dict.fromkeys([*_PAGES, *_INCLUDED]))  # the pages, then the files included into them


def _named(pattern: re.Pattern) -> list[tuple[str, str]]:
    return sorted({(d.relative_to(ROOT).as_posix(), m) for d in DOCS for m in pattern.findall(d.read_text())})


@pytest.mark.parametrize(("doc", "path"), _named(PATH))
def test_named_path_exists(doc, path):
    assert (ROOT / path).exists(), f"{doc} names {path}, which does not exist"


@pytest.mark.parametrize(("doc", "module"), _named(MODULE))
def test_named_command_module_runs(doc, module):
    spec = importlib.util.find_spec(module)
    assert spec is not None, f"{doc} says `python -m {module}`, which is no module"
    if spec.submodule_search_locations:  # a package runs through its __main__
        assert importlib.util.find_spec(module + ".__main__"), f"{doc}: `python -m {module}` has no __main__"


@pytest.mark.parametrize(("doc", "name"), _named(DOTTED))
def test_named_dotted_module_or_attribute_exists(doc, name):
    """``afa.x.y`` in backticks is a module, or an attribute of one (``afa.report.tables.aggregate``)."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        mod = ".".join(parts[:i])
        try:
            spec = importlib.util.find_spec(mod)
        except ModuleNotFoundError:
            spec = None
        if spec is not None:
            rest = parts[i:]
            if rest:
                obj = importlib.import_module(mod)
                for r in rest:
                    assert hasattr(obj, r), f"{doc} names {name}: {mod} has no {'.'.join(rest)}"
                    obj = getattr(obj, r)
            return
    pytest.fail(f"{doc} names {name}, which is no module")


@pytest.mark.parametrize(("doc", "module"), _named(API))
def test_api_page_module_exists(doc, module):
    assert importlib.util.find_spec(module) is not None, f"{doc} renders {module}, which is no module"


@pytest.mark.parametrize(("doc", "path"), _named(SNIPPET))
def test_included_file_exists(doc, path):
    assert (ROOT / path).is_file(), f"{doc} includes {path}, which does not exist"


@pytest.mark.parametrize(("doc", "target"), _named(LINK))
def test_relative_link_resolves(doc, target):
    """A link from a page to another page or file resolves from the page's folder (web addresses aside)."""
    if re.match(r"[a-z]+:", target):
        return
    assert ((ROOT / doc).parent / target).exists(), f"{doc} links to {target}, which does not exist"
