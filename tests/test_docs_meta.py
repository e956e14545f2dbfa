"""The repository's front matter: LICENSE is the licence pyproject.toml declares, CITATION.cff cites this
software and the paper it reproduces, and the site's navigation titles are words, not repository paths."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_license_file_is_the_declared_mit_licence():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"]
    text = (ROOT / "LICENSE").read_text()
    assert declared == "MIT" and text.startswith("MIT License\n"), "LICENSE and pyproject.toml disagree"
    assert "Permission is hereby granted, free of charge" in text and "the afa authors" in text


def test_citation_cites_the_software_and_the_paper():
    """CITATION.cff: the keys CFF 1.2.0 requires, the package's version and licence, and the paper (title and its
    seven authors) as the preferred citation."""
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    for key in ("cff-version", "message", "title", "authors"):
        assert cff.get(key), f"CITATION.cff lacks {key!r}"
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert cff["version"] == project["version"] and cff["license"] == project["license"]
    paper = cff["preferred-citation"]
    assert paper["title"].startswith("Attentive Feature Aggregation")
    families = [a["family-names"] for a in paper["authors"]]
    assert families == ["Tsagkas", "Sochopoulos", "Danier", "Vijayakumar", "Kouris", "Mac Aodha", "Lu"]


def _titles(node) -> list[str]:
    if isinstance(node, list):
        return [t for item in node for t in _titles(item)]
    if isinstance(node, dict):
        return [t for key, value in node.items() for t in [key, *_titles(value)]]
    return []


def test_navigation_titles_are_words():
    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]
    bare = [item for item in nav if isinstance(item, str)]
    for section in nav:
        if isinstance(section, dict):
            for value in section.values():
                bare += [i for i in value if isinstance(i, str)] if isinstance(value, list) else []
    assert not bare, f"nav entries without a title: {bare}"
    paths = [t for t in _titles(nav) if re.search(r"\w/\w|\.md\b|docs/", t)]
    assert not paths, f"navigation titles that are repository paths: {paths}"


def test_readme_first_screen_has_no_commit_hashes():
    """A newcomer's first screen (the README's first 50 lines) names no commits; the snapshots' READMEs do."""
    first = "\n".join((ROOT / "README.md").read_text().splitlines()[:50])
    hashes = re.findall(r"(?<![\w/.-])[0-9a-f]{7,40}(?![\w/.-])", first)
    assert not [h for h in hashes if re.search(r"[a-f]", h) and re.search(r"\d", h)], hashes
