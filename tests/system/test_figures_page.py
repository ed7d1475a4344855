"""`reentry figures` as a student runs it: every figure a PNG, index.html with the
table beneath each, the table's values those of the check functions, and every
picture on the page drawn, as headless Chromium shows it (served over HTTP on
127.0.0.1, so that the page may read its own images' pixels)."""

from __future__ import annotations

import functools
import html.parser
import http.server
import json
import os
import subprocess
import threading

import pytest

from reentry.figures.checks import CHECKS
from reentry.figures.page import number, verdict
from tests.conftest import BIN
from tests.system.browser import chromium, find_chromium

pytestmark = pytest.mark.timeout(300)

# the share of an image's pixels that must differ from its white background
MIN_INK = 0.05


class _Tables(html.parser.HTMLParser):
    """Each figure's heading id and its table's cells, row by row."""

    def __init__(self):
        super().__init__()
        self.figs: dict[str, list[list[str]]] = {}
        self.imgs: list[str] = []
        self._fig = self._row = self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "h2":
            self._fig = a["id"]
            self.figs[self._fig] = []
        elif tag == "img":
            self.imgs.append(a["src"])
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = ""

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._row is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._fig is not None:
            self.figs[self._fig].append(self._row)
            self._row = None


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    r = subprocess.run(
        [BIN, "figures", "--out", str(out)], capture_output=True, text=True, timeout=240
    )
    assert r.returncode == 0, r.stdout + r.stderr
    # progress: a line per figure as it is made
    assert sum(line.startswith("[") for line in r.stdout.splitlines()) == len(CHECKS)
    return out


def test_every_figure_is_a_png_and_the_tables_are_the_checks(built):
    p = _Tables()
    p.feed((built / "index.html").read_text())
    assert len(p.imgs) == len(CHECKS)
    for n, check in CHECKS.items():
        png = built / f"fig{n}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
        fig = check()
        rows = p.figs[fig.slug]
        assert rows[0][:3] == ["quantity", "lecture", "simulated"]
        assert len(rows) - 1 == len(fig.rows)
        for cells, r in zip(rows[1:], fig.rows):
            assert cells[0] == r.quantity
            assert cells[2] == number(r.simulated, r.unit), (n, r.quantity)
            assert cells[3] == number(r.difference, r.unit), (n, r.quantity)
            assert cells[5] == verdict(r)[0]


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


INK = """
Array.from(document.images).map(im => {
  const c = document.createElement('canvas');
  c.width = im.naturalWidth; c.height = im.naturalHeight;
  if (!c.width) return {src: im.getAttribute('src'), width: 0, ink: 0};
  const g = c.getContext('2d'); g.drawImage(im, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let ink = 0;
  for (let i = 0; i < d.length; i += 4)
    if (d[i] < 245 || d[i + 1] < 245 || d[i + 2] < 245) ink++;
  return {src: im.getAttribute('src'), width: im.naturalWidth, ink: ink / (d.length / 4)};
})
"""


def test_every_picture_on_the_page_is_drawn_in_a_browser(built):
    if find_chromium() is None:
        reason = "no Chromium on PATH (apt-get install -y chromium): the page is not looked at"
        if os.environ.get("CI") == "true":
            pytest.fail(reason + " — and CI must test it")
        print(reason)
        pytest.skip(reason)
    srv = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(_Quiet, directory=str(built))
    )
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        with chromium(1200, 900) as b:
            b.open(f"http://127.0.0.1:{srv.server_port}/index.html")
            r = b.call("Runtime.evaluate", expression=INK, returnByValue=True)
            seen = r["result"]["value"]
            (built / "ink.json").write_text(json.dumps(seen, indent=1))
    finally:
        srv.shutdown()
    assert len(seen) == len(CHECKS)
    for im in seen:
        assert im["width"] > 0, im
        assert im["ink"] > MIN_INK, im


def test_an_unknown_figure_is_one_line():
    r = subprocess.run([BIN, "figures", "--only", "7,99"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "no figure 99" in r.stderr, r.stderr
