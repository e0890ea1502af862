"""The built documentation in a real browser: headless Chromium opens the index and a notebook page
of ``build/docs/html`` (``make docs``) and checks that the math is typeset and the figures load.

The pages are served from 127.0.0.1 beside a small harness page that loads each one in an iframe
(same origin), waits for MathJax, and writes what it found into its own DOM, which Chromium dumps:
the typeset formulas (``mjx-container`` elements with a size on the page, none of them a MathJax
error) and the images (loaded, with their natural width). MathJax must come from the build
itself: the machine has no network, so a CDN script would leave the formulas as raw TeX.

``make test`` builds the docs first and sets ``PNSKIT_REQUIRE_DOCS=1``: then a missing build is a
failure, not a skip.
"""

from __future__ import annotations

import functools
import html
import json
import os
import re
import subprocess
import tempfile
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
HTML = Path(os.environ.get("PNSKIT_DOCS_HTML", ROOT / "build" / "docs" / "html"))
NOTEBOOK_PAGE = "notebooks/02_pns_detection_handling.html"

HARNESS = """<!doctype html><html><body><pre id="out">pending</pre><script>
const page = new URLSearchParams(location.search).get("page");
const frame = document.createElement("iframe");
frame.width = 1200; frame.height = 1600; frame.src = page;
document.body.appendChild(frame);
frame.onload = () => {
  let tries = 0;
  const report = () => {
    const d = frame.contentDocument;
    const math = Array.from(d.querySelectorAll("mjx-container"));
    const sized = math.filter(m => m.getBoundingClientRect().width > 0).length;
    const imgs = Array.from(d.querySelectorAll("img"));
    const loaded = imgs.filter(i => i.complete && i.naturalWidth > 0);
    const result = {
      title: d.title, math: math.length, sized: sized, errors: d.querySelectorAll("mjx-merror").length,
      raw_tex: Array.from(d.querySelectorAll(".math")).filter(e => !e.querySelector("mjx-container")).length,
      images: imgs.length, loaded: loaded.length,
      widths: loaded.map(i => i.naturalWidth),
      mathjax: (frame.contentWindow.MathJax && frame.contentWindow.MathJax.version) || null,
      tables: Array.from(d.querySelectorAll(".cell_output table")).map(t => ({
        header: Array.from(t.querySelectorAll("thead th")).map(c => c.textContent.trim()),
        rows: Array.from(t.querySelectorAll("tbody tr")).map(r => Array.from(r.cells).map(c => c.textContent.trim())),
        lines: Array.from(t.querySelectorAll("tbody tr")).map(r => Array.from(r.cells).map(c => {
          const tops = new Set(), walk = d.createTreeWalker(c, NodeFilter.SHOW_TEXT);  // the cell's lines of text
          for (let n = walk.nextNode(); n; n = walk.nextNode()) {
            const range = d.createRange(); range.selectNodeContents(n);
            for (const b of range.getClientRects()) if (b.width > 0) tops.add(Math.round(b.bottom));
          }
          return tops.size;
        })),
      })),
      raw_tables: Array.from(d.querySelectorAll(".cell_output p")).filter(p => p.textContent.trim().startsWith("|")).length,
    };
    const settled = result.math > 0 && result.raw_tex === 0 && result.loaded === result.images;
    if (settled || ++tries > 150) document.getElementById("out").textContent = JSON.stringify(result);
    else setTimeout(report, 100);
  };
  report();
};
</script></body></html>"""


class _Handler(SimpleHTTPRequestHandler):
    """Serves the built docs and, at ``/__harness__.html``, the harness page."""

    def do_GET(self):  # noqa: N802  (http.server's name)
        if self.path.startswith("/__harness__.html"):
            body = HARNESS.encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
            return
        super().do_GET()

    def log_message(self, *args):  # quiet
        pass


@pytest.fixture(scope="module")
def site():
    if not (HTML / "index.html").is_file():
        msg = f"the docs are not built ({HTML / 'index.html'} is missing): run make docs"
        if os.environ.get("PNSKIT_REQUIRE_DOCS"):
            pytest.fail(msg)
        pytest.skip(msg)
    server = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Handler, directory=str(HTML)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def _inspect(chromium: str, site: str, page: str) -> dict:
    """What the harness found on ``page`` once MathJax has run (Chromium's dumped DOM)."""
    with tempfile.TemporaryDirectory(prefix="pnskit-docs-chromium-") as profile:
        args = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
                "--virtual-time-budget=20000", "--dump-dom", f"{site}/__harness__.html?page=/{page}"]
        proc = subprocess.run(args, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    m = re.search(r'<pre id="out">(.*?)</pre>', proc.stdout, re.S)
    assert m, f"no harness output (chromium exit {proc.returncode}): {proc.stderr[-500:]}"
    text = html.unescape(m.group(1))
    assert text != "pending", f"the page {page} never finished loading in Chromium"
    return json.loads(text)


def _scripts(page: str) -> list[str]:
    return re.findall(r'<script[^>]*src="([^"]+)"', (HTML / page).read_text())


@pytest.mark.parametrize("page", ["index.html", NOTEBOOK_PAGE])
def test_math_and_figures_render(chromium, site, page):
    found = _inspect(chromium, site, page)
    assert str(found["mathjax"]).startswith("3."), found  # MathJax 3 itself loaded (not only its configuration)
    assert found["math"] >= 2 and found["sized"] == found["math"], found  # every formula typeset, with a size
    assert found["errors"] == 0 and found["raw_tex"] == 0, found  # no MathJax error, no TeX left raw
    assert found["images"] >= 1 and found["loaded"] == found["images"], found
    assert min(found["widths"]) >= 100, found  # real figures, not broken-image icons


# The table notebook 02 prints of σ, σ_mod and σ_crit along a line into L2 (notebooks/02_pns_detection_handling.md).
SIGMA_TABLE = ["q", "σ", "σ_mod", "# critical", "σ_crit", "‖J⁺_mod‖₂", "1/σ_crit"]


def _number(text: str) -> float:
    return float(text.replace("−", "-"))


def test_notebook_tables_render_as_tables(chromium, site):
    """A Markdown table a notebook prints is an HTML table in the browser (not a paragraph of
    ``| … |``), its numbers are whole: each cell one line high, ``1e-05`` not broken at its hyphen."""
    found = _inspect(chromium, site, NOTEBOOK_PAGE)
    assert found["raw_tables"] == 0, found
    sigma = [t for t in found["tables"] if t["header"] == SIGMA_TABLE]
    assert len(sigma) == 1, [t["header"] for t in found["tables"]]
    rows = sigma[0]["rows"]
    assert len(rows) >= 3 and all(len(r) == len(SIGMA_TABLE) for r in rows), rows
    for r in rows:
        critical, sigma_crit, inverse = int(r[3]), _number(r[4]), _number(r[6])
        assert critical >= 0 and sigma_crit > 0
        assert abs(inverse * sigma_crit - 1) < 0.01, r  # the column 1/σ_crit is 1/σ_crit (3 digits)
    for lines in sigma[0]["lines"]:  # the scalar columns: no number wraps onto a second line
        assert lines[3:] == [1] * (len(SIGMA_TABLE) - 3), sigma[0]["lines"]


def test_the_site_needs_no_network():
    """Every script of the pages is served by the build itself (MathJax included)."""
    for page in ("index.html", NOTEBOOK_PAGE):
        scripts = _scripts(page)
        assert any("mathjax/tex-chtml.js" in s for s in scripts), scripts
        assert not [s for s in scripts if "://" in s], scripts
    assert (HTML / "_static" / "mathjax" / "tex-chtml.js").is_file()


def test_notebook_page_shows_executed_outputs():
    """The notebooks are committed without outputs; the docs show them executed, figures included."""
    text = (HTML / NOTEBOOK_PAGE).read_text()
    assert text.count('class="cell_output') >= 5
    assert re.search(r'<img[^>]+src="\.\./_images/[0-9a-f]+\.png"', text)


@pytest.mark.parametrize("page", sorted(p.name for p in (HTML / "notebooks").glob("*.html")) if HTML.is_dir() else [])
def test_notebook_markdown_tables_are_tables(page):
    """No notebook output is a Markdown table left as text (myst-nb reads them as MyST, tables on)."""
    text = (HTML / "notebooks" / page).read_text()
    outputs = re.findall(r'<div class="cell_output.*?(?=<div class="cell |\Z)', text, re.S)
    raw = [m for o in outputs for m in re.findall(r"<p>\s*\|[^<]*\|", o)]
    assert not raw, f"{page}: {raw[:2]}"
    if page.startswith("05_"):
        assert re.search(r"<table[^>]*>.*?<th[^>]*>\s*(<p>)?\s*fraction", text, re.S), "the look-ahead table of notebook 05"


@pytest.mark.parametrize("page", sorted(p.name for p in (HTML / "notebooks").glob("*.html")) if HTML.is_dir() else [])
def test_notebook_frames_point_at_files_of_the_site(page):
    """The replays a notebook shows in an iframe (standalone meshcat HTML) are part of the site."""
    text = (HTML / "notebooks" / page).read_text()
    for src in re.findall(r'<iframe[^>]*?src="([^"]+)"', text, re.S):
        assert "://" not in src, src
        assert (HTML / "notebooks" / src).is_file(), f"{page}: iframe {src} is not in the build"
