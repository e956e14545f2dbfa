"""The documentation site (mkdocs.yml, docs/): its generated parts are up to date, its navigation names every
page, and the README stays the short entry point it is meant to be. ``mkdocs build --strict`` itself runs in
.ci/run; the paths, modules and links the pages name are checked by tests/test_doc_paths.py."""

from __future__ import annotations

import re
import runpy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _nav_pages(node) -> list[str]:
    """Every page file that mkdocs.yml's nav names, in order."""
    if isinstance(node, str):
        return [node]
    if isinstance(node, list):
        return [p for item in node for p in _nav_pages(item)]
    if isinstance(node, dict):
        return [p for value in node.values() for p in _nav_pages(value)]
    return []


@pytest.fixture(scope="module")
def mkdocs_config() -> dict:
    # mkdocs.yml may hold Python tags (!!python/name:...) for extensions: load them as plain data.
    class Loader(yaml.SafeLoader):
        pass

    Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: None)
    return yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=Loader)


def test_generated_parts_are_up_to_date():
    """docs/configuration.md and the weights table equal what tools/gen_docs.py makes from their sources."""
    res = subprocess.run([sys.executable, str(ROOT / "tools" / "gen_docs.py"), "--check"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert res.returncode == 0, res.stderr


def test_every_schema_key_is_on_the_configuration_page():
    """An independent reading of the schema: every key path is a row of the page's tables, or the heading of its
    section."""
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    page = (DOCS / "configuration.md").read_text()

    def keys(node: dict, prefix: str):
        for name, sub in node.get("properties", {}).items():
            yield prefix + name
            yield from keys(sub, f"{prefix}{name}.")
            if isinstance(sub.get("items"), dict):
                yield from keys(sub["items"], f"{prefix}{name}[].")

    missing = [k for k in keys(schema, "") if f"| `{k}` |" not in page and f"\n### `{k}`\n" not in page]
    assert not missing, f"keys of the schema missing from docs/configuration.md: {missing}"


def test_rule_graph_is_the_workflows():
    """docs/img/rulegraph.dot has the rules and edges that `snakemake --rulegraph` gives now, and the picture
    made from it shows the same rules (regenerate both with `bash tools/docs_images.sh`)."""
    snakemake = Path(sys.executable).with_name("snakemake")
    res = subprocess.run([str(snakemake), "--rulegraph", "--forceall", "--quiet", "--cores", "1"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]

    def graph(dot: str) -> tuple[set[str], set[tuple[str, str]]]:
        label = dict(re.findall(r"^\s*(\d+)\[label = \"([^\"]+)\"", dot, re.M))
        edges = {(label[a], label[b]) for a, b in re.findall(r"^\s*(\d+) -> (\d+)", dot, re.M)}
        return set(label.values()), edges

    committed = (DOCS / "img" / "rulegraph.dot").read_text()
    assert graph(committed) == graph(res.stdout), "docs/img/rulegraph.dot is stale: run bash tools/docs_images.sh"
    svg = (DOCS / "img" / "rulegraph.svg").read_text()
    shown = set(re.findall(r"<text[^>]*>([^<]+)</text>", svg))
    assert shown == graph(committed)[0], "docs/img/rulegraph.svg is not the picture of rulegraph.dot"


def test_nav_names_every_page_and_only_pages_that_exist(mkdocs_config):
    nav = _nav_pages(mkdocs_config["nav"])
    missing = [p for p in nav if not (DOCS / p).is_file()]
    assert not missing, f"mkdocs.yml's nav names pages that do not exist: {missing}"
    assert len(nav) == len(set(nav)), "a page is twice in the nav"
    not_in_nav = mkdocs_config.get("not_in_nav", "").split()
    pages = [p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")]
    left_out = [p for p in pages if p not in nav and not any(Path(p).match(g) for g in not_in_nav)]
    assert not left_out, f"pages under docs/ that mkdocs.yml's nav leaves out: {left_out}"


def test_mkdocs_packages_are_pinned():
    req = (ROOT / "tools" / "requirements.txt").read_text()
    for name in ("mkdocs", "mkdocs-material", r"mkdocstrings\[python\]"):
        assert re.search(rf"^{name}==\S+", req, re.M), f"tools/requirements.txt does not pin {name}"


def test_readme_is_short_and_opens_with_the_two_commands():
    """README.md: at most 150 lines, and its first code block is the main job and the tests, as .ci/run has them."""
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150, f"README.md has {len(readme.splitlines())} lines (at most 150)"
    first = re.search(r"```bash\n(.*?)```", readme, re.S)
    assert first and readme.index("```bash") < readme.index("\n## "), "the README's first block is not first"
    commands = [line.split("#")[0].strip() for line in first.group(1).splitlines()]
    assert commands == [
        "bash tools/install.sh && .venv/bin/snakemake --cores 2",
        "bash tools/install.sh && .venv/bin/python -m pytest -q",
    ]
    assert "bash tools/install.sh && .venv/bin/python -m pytest -q" in (ROOT / ".ci" / "run").read_text()


def test_hook_separates_lists_and_fences_from_a_paragraph_as_github_does():
    fix = runpy.run_path(str(ROOT / "tools" / "mkdocs_hooks.py"))["blank_lines_before_blocks"]
    page = "Intro:\n- a\n  more\n- b\n\nText\n```bash\nx\n- not an item\n```\n1. one\n## Head\n- c\n"
    assert fix(page) == (
        "Intro:\n\n- a\n  more\n- b\n\nText\n\n```bash\nx\n- not an item\n```\n1. one\n## Head\n- c\n"
    )
