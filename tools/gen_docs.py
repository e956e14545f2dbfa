"""Writes the documentation site's generated parts, so they cannot drift from their sources.

    .venv/bin/python tools/gen_docs.py            # rewrite them in place
    .venv/bin/python tools/gen_docs.py --check    # exit 1, naming the stale parts (CI, tests/test_docs_site.py)

Each generated part lives between two markers in a page, ``<!-- generated: NAME -->`` and
``<!-- end generated: NAME -->``; the text around them is written by hand.
- ``config`` in docs/configuration.md: every key of workflow/schemas/config.schema.yaml (type, allowed
  values, default, description), one table per top-level section.
- ``weights`` in docs/parts/pvrs.md: every entry of resources/weights/manifest.yaml (file, where it comes
  from, whether its sha256 is known).

- ``readme-hero``, ``readme-results`` in README.md, ``default-run-summary`` in docs/results/default-run.md and
  ``cpu-study-paired`` in docs/results/cpu-study.md: the snapshots' numbers, from their CSVs
  (tools/docs_results.py), so a re-made snapshot updates the pages that quote it.
- docs/img/fig_results.png, the README's figure: docs/default-run/fig_results.pdf rendered by poppler's
  pdftoppm (``--check`` compares the pixels with a fresh rendering).

The rule graph picture (docs/img/rulegraph.svg) is made by ``snakemake --rulegraph`` and graphviz's dot:
``bash tools/docs_images.sh``.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import yaml
from docs_results import cpu_study_paired, default_run_summary, hero, readme_results

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"
MANIFEST = ROOT / "resources" / "weights" / "manifest.yaml"


def _code(value) -> str:
    """A value as inline code, in YAML's flow style (what a user writes in a config)."""
    text = json.dumps(value) if not isinstance(value, str) else value
    if isinstance(value, (dict, list)):
        text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    elif value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    return f"`{text}`"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell: one line; outside code spans, pipes escaped and no HTML tags
    (``<repo_id>`` would otherwise vanish as an unknown tag). Inside code spans Python-Markdown's tables
    split on no pipe, and an escape would show."""
    parts = " ".join(str(text).split()).split("`")
    safe = (p.replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;") for p in parts[::2])
    parts[::2] = list(safe)
    return "`".join(parts)


def _type(node: dict) -> str:
    """A key's type and allowed values, in words."""
    for alt in ("oneOf", "anyOf"):
        if alt in node:
            return " or ".join(_type(n) for n in node[alt])
    kind = node.get("type", "any")
    kinds = kind if isinstance(kind, list) else [kind]
    words = " or ".join(str(k) for k in kinds)
    if "enum" in node:
        words = "one of " + ", ".join(_code(v) for v in node["enum"])
    if "pattern" in node:
        words += f" matching `{node['pattern']}`"
    bounds = []
    for key, sign in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<")):
        if key in node:
            bounds.append(f"{sign} {node[key]}")
    if bounds:
        words += " (" + ", ".join(bounds) + ")"
    if "array" in kinds:
        items = node.get("items")
        if isinstance(items, dict) and items.get("type") != "object":
            words = "list of " + _type(items).replace("one of ", "values from ", 1)
        if "minItems" in node or "maxItems" in node:
            lo, hi = node.get("minItems"), node.get("maxItems")
            n = "item" if (hi if lo is None else lo) == 1 else "items"
            words += f", {lo} {n}" if lo == hi else f", at least {lo} {n}" if hi is None else f", {lo}-{hi} items"
        if node.get("uniqueItems"):
            words += ", no repeats"
    return words


_UNSET = object()


def _lookup(config: dict, key: str):
    """config.yaml's value of a dotted key ("train.steps"); _UNSET where it sets none (a list's items too)."""
    node = config
    for part in key.split("."):
        if "[]" in part or not isinstance(node, dict) or part not in node:
            return _UNSET
        node = node[part]
    return node


def _rows(node: dict, prefix: str, required: set[str], config: dict | None = None) -> list[str]:
    rows = []
    for name, sub in node.get("properties", {}).items():
        key = f"{prefix}{name}"
        default = _code(sub["default"]) if "default" in sub else ("required" if name in required else "none")
        value = _lookup(config or {}, key)
        nested = isinstance(value, dict) and "properties" in sub
        ours = "" if value is _UNSET or nested else ("same" if _code(value) == default else _code(value))
        rows.append(f"| `{key}` | {_cell(_type(sub))} | {_cell(default)} | {_cell(ours)} | "
                    f"{_cell(sub.get('description', ''))} |")  # fmt: skip
        if "properties" in sub:
            rows += _rows(sub, key + ".", set(sub.get("required", [])), config)
        items = sub.get("items")
        if isinstance(items, dict) and items.get("type") == "object":
            rows += _rows(items, key + "[].", set(items.get("required", [])), config)
    return rows


def _nested(node: dict) -> bool:
    """A section with keys of its own (a mapping, or a list of mappings)."""
    return "properties" in node or (isinstance(node.get("items"), dict) and "properties" in node["items"])


def config_part(schema: dict, config: dict) -> str:
    """The configuration reference: the top-level scalars and lists in one table, then one table per section;
    beside the schema's default, config.yaml's value ("same" where equal, blank where it sets none)."""
    head = "| key | type | schema default | `config.yaml` | description |\n|---|---|---|---|---|"
    required = set(schema.get("required", []))
    props = schema["properties"]
    out = [f"The schema's own description: {_cell(schema['description'])}", "",
           "The schema's default is what a config that leaves a key out gets; the `config.yaml` column is the "
           "default run's own value (\"same\" where it equals the schema's, blank where it sets none).", "",
           "### Top-level keys", "", head]  # fmt: skip
    out += _rows({"properties": {k: v for k, v in props.items() if not _nested(v)}}, "", required, config)
    for name, node in props.items():
        if _nested(node):
            kind = " A list of entries, each with the keys below." if "items" in node else ""
            out += ["", f"### `{name}`", "", _cell(node.get("description", "")) + kind, "", head]
            out += _rows(node, f"{name}.", set(node.get("required", [])), config)
            if isinstance(node.get("items"), dict):
                out += _rows(node["items"], f"{name}[].", set(node["items"].get("required", [])), config)
    return "\n".join(out).rstrip() + "\n"


def weights_part(manifest: dict) -> str:
    """The weights table: one row per manifest entry."""
    rows = ["| PVR | file | from | sha256 in the manifest |", "|---|---|---|---|"]
    for name, entry in manifest.items():
        where = f"PyPI package `{entry['package']}`" if entry.get("package") else (entry.get("url") or "no link known")
        if entry.get("hub_id"):
            where += f"; hub: {entry['hub_id']}"
        sha = f"`{entry['sha256'][:12]}...`" if entry.get("sha256") else "not known (recorded by the lock on first load)"
        rows.append(f"| `{name}` | `{entry['file']}` | {_cell(where)} | {sha} |")
    return "\n".join(rows) + "\n"


def _load(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


PARTS: dict[str, tuple[Path, Callable[[], str]]] = {
    "config": (ROOT / "docs" / "configuration.md", lambda: config_part(_load(SCHEMA), _load(ROOT / "config.yaml"))),
    "weights": (ROOT / "docs" / "parts" / "pvrs.md", lambda: weights_part(_load(MANIFEST))),
    "readme-hero": (ROOT / "README.md", hero),
    "readme-results": (ROOT / "README.md", readme_results),
    "default-run-summary": (ROOT / "docs" / "results" / "default-run.md", default_run_summary),
    "cpu-study-paired": (ROOT / "docs" / "results" / "cpu-study.md", cpu_study_paired),
}
CONDA_ENV = ROOT / "workflow" / "envs" / "afa.yaml"
REQUIREMENTS = ROOT / "tools" / "requirements.txt"
# Pins that serve the developer and the site, not a rule's job: left out of the rules' conda environment.
NOT_IN_JOBS = ("snakemake", "pytest", "ruff", "snakefmt", "mkdocs")


def conda_env(requirements: str) -> str:
    """workflow/envs/afa.yaml: the rules' software for `snakemake --sdm conda`, every runtime pin of
    tools/requirements.txt (Python as the installer's: 3.12)."""
    pins = [line.split("#")[0].strip() for line in requirements.splitlines()]
    pins = [p for p in pins if p and not p.startswith(NOT_IN_JOBS)]
    head = (
        "# Software of every rule, for `snakemake --sdm conda`: made by tools/gen_docs.py from the pins of\n"
        "# tools/requirements.txt (the reference install, tools/install.sh); do not edit by hand.\n"
        "# afa itself and sam2 are not in it: install them into the environment as tools/install.sh does\n"
        "# (docs/installation.md, \"With conda instead\").\n"
    )
    body = "channels:\n  - conda-forge\n  - nodefaults\ndependencies:\n  - python=3.12\n  - pip\n  - graphviz\n  - pip:\n"
    return head + body + "".join(f"      - {json.dumps(p) if ('<' in p or '>' in p) else p}\n" for p in pins)


def stale_files(check: bool) -> list[str]:
    """Whole files made from their sources."""
    stale = []
    for path, text in ((CONDA_ENV, conda_env(REQUIREMENTS.read_text())),):
        if not path.is_file() or path.read_text() != text:
            stale.append(f"{path.relative_to(ROOT)} (from {REQUIREMENTS.relative_to(ROOT)})")
            if not check:
                path.write_text(text)
    return stale


# Pictures made from a snapshot's figure: the PNG and the PDF it is rendered from.
IMAGES = {ROOT / "docs" / "img" / "fig_results.png": ROOT / "docs" / "default-run" / "fig_results.pdf"}


def render_png(pdf: Path, png: Path) -> None:
    """The PDF's first page as a PNG, its longer side 1600 pixels (pdftoppm, Debian's poppler-utils)."""
    if shutil.which("pdftoppm") is None:
        raise SystemExit("pdftoppm is missing: install Debian's poppler-utils (bash tools/install.sh does)")
    cmd = ["pdftoppm", "-png", "-singlefile", "-f", "1", "-l", "1", "-scale-to", "1600", str(pdf), str(png.with_suffix(""))]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)


def same_picture(a: Path, b: Path) -> bool:
    """Two PNGs show the same picture: equal sizes, and pixels within 2 grey levels on average (another
    poppler version may antialias a little differently)."""
    import numpy as np
    from PIL import Image

    x, y = (np.asarray(Image.open(p).convert("RGB"), dtype=np.int16) for p in (a, b))
    return x.shape == y.shape and float(np.abs(x - y).mean()) < 2.0


def stale_images(check: bool) -> list[str]:
    stale = []
    for png, pdf in IMAGES.items():
        with tempfile.TemporaryDirectory() as tmp:
            fresh = Path(tmp) / png.name
            render_png(pdf, fresh)
            if not png.is_file() or not same_picture(png, fresh):
                stale.append(f"{png.relative_to(ROOT)} (rendered from {pdf.relative_to(ROOT)})")
                if not check:
                    shutil.copyfile(fresh, png)
    return stale


def render(page: str, name: str, body: str) -> str:
    """The page with the text between NAME's markers replaced by body."""
    start, end = f"<!-- generated: {name} -->", f"<!-- end generated: {name} -->"
    pattern = re.compile(re.escape(start) + r"\n.*?" + re.escape(end), re.S)
    if not pattern.search(page):
        raise SystemExit(f"no '{start}' ... '{end}' markers in the page of part {name!r}")
    note = "<!-- made by tools/gen_docs.py from its source: do not edit by hand -->\n"
    return pattern.sub(lambda _: f"{start}\n{note}\n{body}\n{end}", page, count=1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a generated part is stale")
    args = ap.parse_args(argv)
    stale = []
    for name, (path, make) in PARTS.items():
        old = path.read_text()
        new = render(old, name, make())
        if new != old:
            stale.append(f"{path.relative_to(ROOT)} (part {name})")
            if not args.check:
                path.write_text(new)
    stale += stale_files(args.check) + stale_images(args.check)
    if args.check and stale:
        print("stale generated documentation: " + ", ".join(stale), file=sys.stderr)
        print("regenerate with: .venv/bin/python tools/gen_docs.py", file=sys.stderr)
        return 1
    print(("rewrote: " + ", ".join(stale)) if stale else "generated documentation is up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
