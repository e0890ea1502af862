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
def test_notebook_frames_point_at_files_of_the_site(page):
    """The replays a notebook shows in an iframe (standalone meshcat HTML) are part of the site."""
    text = (HTML / "notebooks" / page).read_text()
    for src in re.findall(r'<iframe[^>]*?src="([^"]+)"', text, re.S):
        assert "://" not in src, src
        assert (HTML / "notebooks" / src).is_file(), f"{page}: iframe {src} is not in the build"
