"""MkDocs hook (mkdocs.yml ``hooks:``): the results snapshots' figures shown as images on the site.

The snapshots (docs/default-run/, docs/cpu-study/, docs/twin-run/, docs/kuka-run/) hold their figures as the
run wrote them: PDFs, which a browser does not show inline, and a few PNGs. At build time each PDF page is
rendered to a PNG with poppler's ``pdftoppm`` (Debian's poppler-utils, which tools/install.sh installs) and
added to the site beside its PDF, as ``<folder>/figures/<name>.png``; nothing rendered is committed.

A page shows a folder's figures with a marker on a line of its own, which GitHub shows as nothing:

    <!-- figures: default-run -->       the figures directly in docs/default-run/
    <!-- figures: twin-run/** -->       and those of its sub-folders, each under its folder's name

Each figure is an image, its caption (the first sentence of the report's caption in workflow/report/, else
a caption below), and a link to the PDF. tests/test_docs_figures.py counts the images against the PDFs and
opens the pages in a headless browser.
"""

from __future__ import annotations

import hashlib
import posixpath
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
CAPTIONS_DIR = ROOT / "workflow" / "report"
MARK = re.compile(r"^<!-- figures: ([\w.-]+(?:/[\w.-]+)*?)(/\*\*)? -->[ \t]*$", re.M)
SUFFIXES = (".pdf", ".png")
SKIP = ("img/", "figures/")  # the site's own pictures; the rendered figures themselves
FIRST = ("fig_results.pdf",)  # a folder's headline figure, shown before the others
LONG_SIDE = 1600  # pixels of a rendered figure's longer side
# Figures that no report caption (workflow/report/<name>.rst) describes.
CAPTIONS = {
    "twin_diagnostics": "The twin's diagnostic ladder: each rung's score on the held-out layouts.",
}
STRIP = re.compile(r"strip_(?P<policy>[a-z]+)_(?P<domain>[a-z]+)")  # the twin's frame strips: strip_afa_ood.png
POLICIES = {"pvr": "PVR", "afa": "PVR+AFA", "ss": "PVR+SS", "tl": "PVR+TL"}
DOMAINS = {"id": "in domain", "ood": "out of domain"}
_cache: dict[str, Path] = {}  # a PDF's sha256 -> its rendered PNG (mkdocs serve rebuilds often)
_tmp: Path | None = None


def figures(docs: Path, folder: str, recursive: bool = False) -> list[str]:
    """The figures (PDFs and PNGs) of one folder of docs/, as paths relative to docs/, sorted; sub-folders'
    after the folder's own when recursive."""
    base = docs / folder
    if not base.is_dir():
        raise ValueError(f"a figures marker names {folder!r}, which is no folder under {docs}")
    found = base.rglob("*") if recursive else base.iterdir()
    rel = [p.relative_to(docs).as_posix() for p in found if p.is_file() and p.suffix in SUFFIXES]
    rel = [r for r in rel if not any(s in r for s in SKIP)]
    first = lambda r: posixpath.basename(r) not in FIRST  # noqa: E731 (the headline figure leads)
    return sorted(rel, key=lambda r: (r.count("/"), posixpath.dirname(r), first(r), r))


def rendered(rel_pdf: str) -> str:
    """Where the PNG rendered from a PDF lives in the site, relative to docs/."""
    folder, name = posixpath.split(rel_pdf)
    return posixpath.join(folder, "figures", posixpath.splitext(name)[0] + ".png")


def render(pdf: Path) -> Path:
    """The PDF's first page as a PNG (its longer side LONG_SIDE pixels), rendered once per content."""
    global _tmp
    key = hashlib.sha256(pdf.read_bytes()).hexdigest()
    if key in _cache and _cache[key].is_file():
        return _cache[key]
    tool = shutil.which("pdftoppm")
    if tool is None:
        raise RuntimeError(
            "pdftoppm is needed to show the snapshots' PDF figures on the site: install Debian's poppler-utils "
            "(bash tools/install.sh does)"
        )
    _tmp = _tmp or Path(tempfile.mkdtemp(prefix="afa-docs-figures-"))
    out = _tmp / key
    cmd = [tool, "-png", "-singlefile", "-f", "1", "-l", "1", "-scale-to", str(LONG_SIDE), str(pdf), str(out)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    _cache[key] = out.with_suffix(".png")
    return _cache[key]


def first_sentence(text: str) -> str:
    """Text up to the first '.' or ':' outside brackets that a capital follows (Jinja templates cut off)."""
    depth = 0
    for i, ch in enumerate(text):
        depth += (ch in "([{") - (ch in ")]}")
        if depth == 0 and ch in ".:" and text[i + 1 : i + 3][:1] == " " and text[i + 2 : i + 3].isupper():
            return text[:i].rstrip() + "."
    return text.split("{{")[0].rstrip(" (") + ("" if text.endswith(".") else ".")


def caption(rel: str) -> str:
    """One sentence saying what a figure shows."""
    stem = posixpath.splitext(posixpath.basename(rel))[0]
    rst = CAPTIONS_DIR / f"{stem}.rst"
    if rst.is_file():
        return first_sentence(" ".join(rst.read_text().split()).replace("``", "`").replace("**", ""))
    strip = STRIP.fullmatch(stem)
    if strip:
        policy = POLICIES.get(strip["policy"], strip["policy"])
        return f"Frames of one {policy} rollout, {DOMAINS.get(strip['domain'], strip['domain'])}."
    return CAPTIONS.get(stem, stem.replace("_", " ") + ".")


def figure_markdown(page_dir: str, rel: str) -> str:
    """One figure: the image, its caption and (for a PDF) the link to it, linked from a page in page_dir."""
    image = rendered(rel) if rel.endswith(".pdf") else rel
    src = posixpath.relpath(image, page_dir or ".")
    text = caption(rel)
    alt = text.replace("[", "(").replace("]", ")")
    line = f"*{text}* `docs/{rel}`"
    if rel.endswith(".pdf"):
        line += f" ([PDF]({posixpath.relpath(rel, page_dir or '.')}))"
    return f"![{alt}]({src})\n\n{line}\n"


def expand(markdown: str, page_dir: str, docs: Path) -> str:
    """The page with each figures marker replaced by its folder's figures."""

    def one(match: re.Match) -> str:
        folder, recursive = match.group(1), bool(match.group(2))
        blocks, current = [], None
        for rel in figures(docs, folder, recursive):
            sub = posixpath.dirname(rel)
            if recursive and sub != current and sub != folder:
                blocks.append(f"**`docs/{sub}/`**\n")
            current = sub
            blocks.append(figure_markdown(page_dir, rel))
        return "\n".join(blocks)

    return MARK.sub(one, markdown)


def on_files(files, config, **kwargs):
    """Add the PNG of every PDF figure to the site."""
    docs = Path(config["docs_dir"])
    for pdf in sorted(docs.rglob("*.pdf")):
        rel = pdf.relative_to(docs).as_posix()
        if not any(s in rel for s in SKIP):
            files.append(File.generated(config, rendered(rel), abs_src_path=str(render(pdf))))
    return files


def on_page_markdown(markdown: str, page, config, **kwargs) -> str:
    return expand(markdown, posixpath.dirname(page.file.src_uri), Path(config["docs_dir"]))
