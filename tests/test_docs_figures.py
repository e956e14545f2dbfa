"""The built site shows every figure of every results snapshot as an image (tools/mkdocs_figures.py renders
the PDFs at build time): the gallery holds one image per snapshot PDF and PNG, each results page its own
snapshot's figures, and a real headless browser (Debian's Chromium) loads every image of every built page."""

from __future__ import annotations

import functools
import http.server
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# The snapshot folders, and the page that shows each one's own figures.
SNAPSHOTS = {
    "default-run": "results/default-run.md",
    "cpu-study": "results/cpu-study.md",
    "twin-run": "results/twin.md",
    "kuka-run": "kuka.md",
}
IMG = re.compile(r"<img\b[^>]*\bsrc=\"([^\"]+)\"")
CHROMIUM_FLAGS = [  # what works here as root, without network (/work/.library/env/machines/python.md)
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip

pytestmark = pytest.mark.slow  # one strict build of the site, ~20 s on 2 cores


def _figures(folder: str, recursive: bool) -> list[Path]:
    """A snapshot folder's figures, found independently of the hook: its PDFs and PNGs."""
    base = DOCS / folder
    found = base.rglob("*") if recursive else base.iterdir()
    return sorted(p for p in found if p.suffix in (".pdf", ".png") and "figures" not in p.parts)


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", "not a PNG"
    return struct.unpack(">II", data[16:24])


def _page_html(site: Path, page: str) -> Path:
    stem = page.removesuffix(".md")
    return site / ("index.html" if stem == "index" else f"{stem}/index.html")


def _sources(site: Path, page: str) -> list[Path]:
    """The files the images of a built page load, resolved from the page's URL."""
    html = _page_html(site, page)
    return [(html.parent / src).resolve() for src in IMG.findall(html.read_text())]


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    mkdocs = Path(sys.executable).with_name("mkdocs")
    res = subprocess.run([str(mkdocs), "build", "--strict", "--quiet", "--site-dir", str(out)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600, env=dict(os.environ, NO_MKDOCS_2_WARNING="1"))  # fmt: skip
    assert res.returncode == 0, res.stderr[-4000:]
    return out


def test_every_snapshot_pdf_is_one_page():
    """The hook shows a PDF's first page; a figure of several pages would lose the rest."""
    for pdf in [p for folder in SNAPSHOTS for p in _figures(folder, True) if p.suffix == ".pdf"]:
        info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True).stdout
        assert re.search(r"^Pages:\s+1$", info, re.M), f"{pdf} has several pages"


def test_gallery_shows_every_snapshot_figure_as_an_image(site):
    """One image per snapshot PDF and PNG, each a PNG file of the site with a non-zero size; a PDF's image is
    the PNG rendered beside it (<folder>/figures/<name>.png)."""
    expected = []
    for folder in SNAPSHOTS:
        for fig in _figures(folder, recursive=True):
            png = fig.with_suffix(".png") if fig.suffix == ".png" else fig.parent / "figures" / (fig.stem + ".png")
            expected.append((site / png.relative_to(DOCS)).resolve())
    shown = _sources(site, "gallery.md")
    assert sorted(shown) == sorted(expected), "the gallery's images are not the snapshots' figures"
    for png in shown:
        width, height = _png_size(png.read_bytes())
        assert width > 0 and height > 0, png


@pytest.mark.parametrize(("folder", "page"), SNAPSHOTS.items())
def test_results_page_shows_its_snapshots_figures(site, folder, page):
    own = {fig.stem for fig in _figures(folder, recursive=False)}
    shown = {p.stem for p in _sources(site, page) if (site / folder) in p.parents}
    assert own and own <= shown, f"{page} does not show {sorted(own - shown)} of docs/{folder}/"


def _chromium() -> str:
    direct = Path("/usr/lib/chromium/chromium")  # the binary itself, not Debian's shell wrapper
    found = str(direct) if direct.is_file() else shutil.which("chromium")
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("Debian's chromium is not installed: .ci/run installs it (apt-get install chromium)")
        pytest.skip("needs Debian's Chromium: apt-get install chromium (.ci/run installs it)")
    return found


HARNESS = """<!doctype html><html><body><pre id="out">pending</pre><script>
async function check(url) {
  const frame = document.createElement('iframe');
  const loaded = new Promise(done => frame.onload = done);
  frame.src = url; document.body.appendChild(frame); await loaded;
  const images = Array.from(frame.contentDocument.images);
  await Promise.all(images.map(i => i.complete ? null : new Promise(done => { i.onload = done; i.onerror = done; })));
  return images.map(i => [i.getAttribute('src'), i.naturalWidth]);
}
(async () => { const out = {}; for (const page of PAGES) out[page] = await check(page);
  document.getElementById('out').textContent = JSON.stringify(out); })();
</script></body></html>"""


def test_a_browser_loads_every_image_of_every_built_page(site):
    """Headless Chromium opens each built page that has an image (in a same-origin frame of a page served on
    localhost) and reports every image's naturalWidth: all above 0, and as many images as the HTML has."""
    chromium = _chromium()
    pages = {f"/{p.relative_to(site).as_posix()}": len(IMG.findall(p.read_text())) for p in site.rglob("*.html")}
    pages = {url: n for url, n in pages.items() if n}
    assert "/gallery/index.html" in pages
    (site / "_image_check.html").write_text(HARNESS.replace("PAGES", json.dumps(sorted(pages))))
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/_image_check.html"
        with tempfile.TemporaryDirectory() as profile:
            cmd = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--virtual-time-budget=60000",
                   "--dump-dom", url]  # fmt: skip
            res = _run_browser(cmd, timeout=300)
    finally:
        server.shutdown()
    found = re.search(r'<pre id="out">(\{.*?\})</pre>', res.stdout, re.S)
    assert found, f"the browser reported nothing: {res.stderr[-2000:]}"
    loaded = json.loads(found.group(1).replace("&amp;", "&").replace("&quot;", '"'))
    assert {url: len(images) for url, images in loaded.items()} == pages
    broken = [(url, src) for url, images in loaded.items() for src, width in images if width <= 0]
    assert not broken, f"images the browser could not load: {broken}"


def _run_browser(cmd: list[str], timeout: float) -> subprocess.CompletedProcess:
    """Run the browser in a process group of its own and kill the whole group on a timeout: Debian's
    /usr/bin/chromium is a shell wrapper that does not always exec, so killing it alone left its renderer
    spinning on both cores after the test had failed."""
    import signal

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"headless Chromium did not report within {timeout:.0f} s (killed with its children)")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:  # the test's output is its assertions, not a request log
        pass


def _module_file(dotted: str) -> Path | None:
    base = ROOT.joinpath(*dotted.split("."))
    for path in (base / "__init__.py", base.with_suffix(".py")):
        if path.is_file():
            return path
    return None


def _imported_names(path: Path) -> set[str]:
    """Names a module imports rather than defines (its re-exports, where it is a package's __init__)."""
    import ast

    tree = ast.parse(path.read_text())
    return {(a.asname or a.name).split(".")[0] for node in ast.walk(tree)
            if isinstance(node, (ast.Import, ast.ImportFrom)) for a in node.names}  # fmt: skip


def test_api_pages_document_each_object_once_where_it_is_defined(site):
    """No heading of the API pages is a re-export (a name a module imports, read from its source with ast):
    a package's public face is documented once, in the module that defines each object
    (tools/mkdocs_templates/)."""
    reexports, headings = [], 0
    for page in sorted((site / "api").glob("*/index.html")):
        for ident in re.findall(r'<h[2-6] id="(afa\.[\w.]+)"', page.read_text()):
            headings += 1
            parts = ident.split(".")
            for i in range(len(parts) - 1, 0, -1):  # the longest prefix that is a module of afa/
                module = _module_file(".".join(parts[:i]))
                if module is not None:
                    if _module_file(".".join(parts[: i + 1])) is None and parts[i] in _imported_names(module):
                        reexports.append(ident)
                    break
    assert headings > 200, f"only {headings} headings on the API pages"
    assert not reexports, f"re-exports documented beside their definitions: {reexports[:20]}"
