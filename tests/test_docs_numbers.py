"""A results page or the README states no number that its snapshot's files do not hold. The generated parts
(tools/gen_docs.py, from the snapshots' CSVs) are held by ``gen_docs.py --check`` (tests/test_docs_site.py);
this test reads the text around them: every decimal number there (87.5, -50.0, 10.4) must be a value of the
snapshot's files (its CSVs, tables, JSON and README), as written or in % (0.875 -> 87.5), at the page's
precision. Integers (seeds, rollouts, steps) are not checked: too many of them are counts of the config."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# Each page, and the snapshot folders whose numbers it may state.
PAGES = {
    "docs/results/default-run.md": ("default-run",),
    "docs/results/cpu-study.md": ("cpu-study",),
    "docs/results/twin.md": ("twin-run",),
    "README.md": ("default-run", "cpu-study", "twin-run", "kuka-run"),
}
DECIMAL = re.compile(r"(?<![\w.])[-+]?\d+\.\d+(?![\w.]|\.\d)")
NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
GENERATED = re.compile(r"<!-- generated: (\S+) -->.*?<!-- end generated: \1 -->", re.S)
CODE = re.compile(r"```.*?```|`[^`\n]*`", re.S)  # commands, paths and versions, not results


@cache
def held(folder: str) -> frozenset[str]:
    """Every number of a snapshot folder's text files, at 0-3 decimals, as written and times 100."""
    out: set[str] = set()
    for path in (DOCS / folder).rglob("*"):
        if path.suffix not in (".csv", ".md", ".json") or not path.is_file():
            continue
        for token in NUMBER.findall(path.read_text(errors="replace")):
            value = abs(float(token))
            for v in (value, 100 * value):
                out.update(f"{v:.{d}f}" for d in range(4))
    return frozenset(out)


def prose(page: str) -> str:
    """The page's own text: without its generated parts and code."""
    text = GENERATED.sub("", (ROOT / page).read_text())
    if page == "README.md":  # only its results section quotes snapshots
        start = text.index("\n## Results")
        text = text[start : text.index("\n## ", start + 1)]
    return CODE.sub("", text)


@pytest.mark.parametrize("page", PAGES)
def test_page_states_only_numbers_its_snapshots_hold(page):
    pool = frozenset().union(*(held(f) for f in PAGES[page]))
    stray = sorted({n for n in DECIMAL.findall(prose(page)) if n.lstrip("+-") not in pool})
    assert not stray, f"{page} states {stray}, which no file of {PAGES[page]} holds: generate or drop them"


def test_the_check_catches_a_number_the_snapshot_does_not_hold():
    """An independent control: a made-up value is not in the default run's files, a real one is."""
    assert "87.5" in held("default-run") and "12.5" in held("default-run")
    assert "87.3" not in held("default-run")
