"""`reentry report` of a recorded session: a lockstep capsule flight (sim, guidance, the
human model as pilot-1, a standby autopilot, recorder as processes) that the test hands
to the autopilot at 30 s and resets at 60 s of sim time, so the log holds two flights,
the first flown by both pilots.

The report must parse as HTML and hold its pictures as PNG data: URIs; its scores (the
JSON in the page) must equal what this test computes itself from the log's states,
and the split into flights what `reentry resim --json` finds. A truncated copy of the
log reports what it holds with a note of what was lost, overlaid on the whole log. In
headless Chromium every <img> of the report has a natural width and more than 5 %
non-background pixels. Bad input is one line and exit 2.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import shlex
import shutil
import subprocess
import threading
import uuid
from html.parser import HTMLParser

import pytest
from PIL import Image

from contract import bus
from flightlog.reader import read_mcap
from reentry import cli
from reentry.fly import report_command
from tests.conftest import BIN
from tests.system.browser import chromium, find_chromium
from tests.system.conftest import Observer

pytestmark = pytest.mark.timeout(240)

HANDOVER_AT_S = 30.0
RESET_AT_S = 60.0
SESSION = f"report-{uuid.uuid4().hex[:8]}"  # its own session file, whatever else runs
LOAD_LIMIT_G = 10.0  # the capsule preset's
HEAT_LIMIT_WPM2 = 5e6


class Page(HTMLParser):
    """The images and the scores' JSON of a report."""

    def __init__(self):
        super().__init__()
        self.imgs: list[dict] = []
        self.scores_json = ""
        self._in_scores = False
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a)
        self._in_scores = tag == "script" and a.get("id") == "scores"

    def handle_endtag(self, tag):
        if tag == "script":
            self._in_scores = False

    def handle_data(self, data):
        if self._in_scores:
            self.scores_json += data
        else:
            self.text.append(data)


def parse(path) -> Page:
    p = Page()
    p.feed(open(path, encoding="utf-8").read())
    p.close()
    return p


def report(*args):
    return subprocess.run(
        [BIN, "report", *map(str, args)], capture_output=True, text=True, timeout=120
    )


@pytest.fixture(scope="module")
def session_log(tmp_path_factory):
    """A lockstep flight handed over at HANDOVER_AT_S and reset at RESET_AT_S: (mcap
    path, run's summary)."""
    tmp = tmp_path_factory.mktemp("report")
    mcap = tmp / "flight.mcap"
    ep = bus.free_tcp_endpoint()
    obs = Observer(SESSION, [], listen=[ep])
    sent = threading.Event()

    def reached(t_s):
        return any(m is not None and m.t_ns * 1e-9 >= t_s for _, m in obs.of("sim/state"))

    def watch():
        handed = False
        while not sent.is_set():
            if not handed and reached(HANDOVER_AT_S):
                obs.command("handover", target="autopilot")
                handed = True
            if reached(RESET_AT_S):
                obs.command("reset")
                sent.set()
            sent.wait(0.01)

    threading.Thread(target=watch, daemon=True).start()
    try:
        r = subprocess.run(
            [
                BIN,
                "run",
                "lunar-return-capsule",
                "--clock",
                "lockstep",
                "--rate-hz",
                "2",
                "--pilot",
                "human-model",
                "--standby-autopilot",
                "--session",
                SESSION,
                "--connect",
                ep,
                "--wait-for",
                "observer",
                "--mcap",
                str(mcap),
                "--json",
            ],
            capture_output=True,
            text=True,
            timeout=180,
        )
    finally:
        sent.set()
        obs.close()
    assert r.returncode == 0, r.stderr[-3000:]
    return mcap, json.loads(r.stdout.strip().splitlines()[-1])


def flights_from_states(mcap):
    """The log's states, split where the step goes back (the reset)."""
    out = []
    for _, _, st in read_mcap(str(mcap), "sim/state", order="file"):
        if not out or st.step < out[-1][-1].step:
            out.append([])
        out[-1].append(st)
    return out


def expected(states) -> dict:
    """The scores, computed here from the states."""
    t = [s.t_ns * 1e-9 for s in states]
    peak = max(range(len(states)), key=lambda i: states[i].load_g)
    near = over = q_near = 0.0
    for i in range(1, len(states)):
        dt = t[i] - t[i - 1]
        near += dt if states[i].load_g >= 0.9 * LOAD_LIMIT_G else 0.0
        over += dt if states[i].load_g > LOAD_LIMIT_G else 0.0
        q_near += dt if states[i].heat_rate_wpm2 >= 0.9 * HEAT_LIMIT_WPM2 else 0.0
    signs = [1 if s.bank_deg > 0 else -1 for s in states if abs(s.bank_deg) >= 5.0]
    return {
        "steps": len(states),
        "t_end_s": t[-1],
        "miss_m": states[-1].range_to_go_m,
        "peak_load_g": states[peak].load_g,
        "t_peak_load_s": t[peak],
        "load_near_s": near,
        "load_over_s": over,
        "heat_near_s": q_near,
        "peak_heat_rate_wpm2": max(s.heat_rate_wpm2 for s in states),
        "heat_load_jpm2": states[-1].heat_load_jpm2,
        "bank_reversals": sum(1 for a, b in zip(signs, signs[1:]) if a != b),
    }


def got(score: dict) -> dict:
    return {
        "steps": score["steps"],
        "t_end_s": score["t_end_s"],
        "miss_m": score["miss_m"],
        "peak_load_g": score["load"]["peak"],
        "t_peak_load_s": score["load"]["t_peak_s"],
        "load_near_s": score["load"]["near_s"],
        "load_over_s": score["load"]["over_s"],
        "heat_near_s": score["heat_rate"]["near_s"],
        "peak_heat_rate_wpm2": score["heat_rate"]["peak"],
        "heat_load_jpm2": score["heat_load_jpm2"],
        "bank_reversals": score["bank_reversals"],
    }


@pytest.fixture(scope="module")
def report_html(session_log):
    """The session's report, made by the command `reentry fly` prints as it ends: the
    HTML file's path (beside the log)."""
    mcap, _ = session_log
    cmd = shlex.split(report_command(str(mcap)))
    assert cmd[:2] == ["reentry", "report"]
    r = subprocess.run([BIN, *cmd[1:]], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    out = mcap.with_suffix(".html")
    assert r.stdout.strip() == str(out) and out.is_file()
    assert "drawing the ground track" in r.stderr  # it says what it is doing
    return out


def test_the_report_scores_each_flight_between_resets(session_log, report_html):
    mcap, summary = session_log
    page = parse(report_html)
    # the pictures: ground track, time series, corridor, and one attitude picture per flight
    assert len(page.imgs) == 5
    for img in page.imgs:
        assert img["src"].startswith("data:image/png;base64,"), img.get("alt")
        png = Image.open(io.BytesIO(base64.b64decode(img["src"].split(",", 1)[1])))
        assert png.format == "PNG" and png.size[0] > 500
    assert "http" not in "".join(i["src"][:30] for i in page.imgs)

    scores = json.loads(page.scores_json)
    flights = flights_from_states(mcap)
    assert len(flights) == len(scores) == 2
    assert flights[0][-1].t_ns * 1e-9 >= RESET_AT_S
    for flight, score in zip(flights, scores):
        assert got(score) == expected(flight)
    assert [s["outcome"] for s in scores] == ["reset", "landed"]
    # who flew: pilot-1 to the hand-over, the autopilot from there, and after the reset
    handover = next(s for s in flights[0] if s.control_pilot_id == "autopilot")
    assert handover.t_ns * 1e-9 >= HANDOVER_AT_S
    t0 = flights[0][0].t_ns * 1e-9
    by = scores[0]["flown_by_s"]
    assert by.keys() == {"pilot-1", "autopilot"}
    assert by["pilot-1"] == pytest.approx(handover.t_ns * 1e-9 - 0.5 - t0, abs=1e-9)
    assert by["pilot-1"] + by["autopilot"] == pytest.approx(scores[0]["t_end_s"] - t0)
    assert scores[1]["flown_by_s"].keys() == {"autopilot"}

    # the last flight is the one the sim summarised; resim splits the log the same way
    last = scores[-1]
    assert last["heat_load_jpm2"] == summary["heat_load_jpm2"]
    assert last["miss_m"] == summary["miss_m"]
    assert last["t_end_s"] == pytest.approx(summary["time_of_flight_s"], abs=1e-9)
    # the miss's parts along and across the track make up the range to go (a small arc)
    parts = math.hypot(last["miss_along_m"], last["miss_cross_m"])
    assert parts == pytest.approx(last["miss_m"], rel=0.01, abs=1.0)
    rs = subprocess.run([BIN, "resim", str(mcap), "--json"], capture_output=True, text=True)
    assert rs.returncode == 0, rs.stderr[-2000:]
    resim = json.loads(rs.stdout)
    assert resim["exact"] and resim["segments"] == len(scores)
    assert resim["states_compared"] == sum(s["steps"] for s in scores)
    assert resim["resim_outcome"] == last["outcome"]

    # the table says it in words: the reset flight's outcome, the load limit
    text = " ".join(page.text)
    assert "flight.mcap" in text and "lunar-return-capsule" in text
    assert f"{100 * last['load']['peak'] / LOAD_LIMIT_G:.0f} % of 10.00 g" in text


def test_a_truncated_log_reports_what_it_holds_beside_the_whole(session_log, tmp_path):
    mcap, _ = session_log
    cut = tmp_path / "cut.mcap"
    data = open(mcap, "rb").read()
    cut.write_bytes(data[: len(data) // 2])
    out = tmp_path / "both.html"
    r = report(mcap, cut, "--out", out)
    assert r.returncode == 0, r.stderr[-3000:]
    page = parse(out)
    text = " ".join(page.text)
    assert "This log is incomplete" in text and "no footer" in text
    scores = json.loads(page.scores_json)
    whole = [s for s in scores if s["file"] == str(mcap)]
    part = [s for s in scores if s["file"] == str(cut)]
    assert len(whole) == 2 and 1 <= len(part) <= 2
    # what the truncated copy holds is the start of the whole, flight by flight
    held = flights_from_states(cut)
    assert [s["steps"] for s in part] == [len(f) for f in held]
    assert got(part[0]) == expected(held[0])
    assert part[-1]["steps"] < whole[len(part) - 1]["steps"]
    assert len(page.imgs) == 3 + len(whole) + len(part)


def test_bad_input_is_one_line(tmp_path, capsys):
    """Each refused with one line and exit 2 (through the command table in this process:
    a process start per case is the same code path, seconds slower)."""
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a flight log at all")
    for args, what in (
        ([tmp_path / "nope.mcap"], "no such file"),
        ([junk], "not a readable MCAP"),
        ([junk, "--out", tmp_path / "no" / "dir.html"], "no directory"),
        ([junk, "--out", tmp_path], "a directory"),
    ):
        assert cli.main(["report", *map(str, args)]) == 2, args
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and what in lines[0], err
        assert lines[0].startswith("reentry report: ")


IMAGES_JS = """(async () => {
  const out = [];
  for (const img of document.images) {
    await img.decode().catch(() => null);
    const w = img.naturalWidth, h = img.naturalHeight;
    let ink = 0;
    if (w > 0 && h > 0) {
      const c = document.createElement('canvas');
      c.width = w; c.height = h;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      const d = g.getImageData(0, 0, w, h).data;
      const r0 = d[0], g0 = d[1], b0 = d[2];  // the background: the corner's colour
      for (let i = 0; i < d.length; i += 4)
        if (Math.abs(d[i] - r0) + Math.abs(d[i + 1] - g0) + Math.abs(d[i + 2] - b0) > 30) ink++;
      ink /= w * h;
    }
    out.push({alt: img.alt, width: w, ink: ink});
  }
  return out;
})()"""


def images_in_chromium(html_path) -> list[dict]:
    """Every <img> of a page as headless Chromium decodes it: width, share of ink."""
    if find_chromium() is None:
        reason = "no Chromium on PATH (apt-get install -y chromium): the report's images untested"
        if os.environ.get("CI") == "true":
            pytest.fail(reason + " — and CI must test it")
        pytest.skip(reason)
    with chromium(1200, 900) as b:
        b.open("file://" + os.path.abspath(html_path))
        return b.evaluate(IMAGES_JS)


def test_every_image_of_the_report_shows_in_chromium(report_html, tmp_path):
    # no other file: the page still shows when moved away from the log
    moved = tmp_path / "alone" / "r.html"
    moved.parent.mkdir()
    shutil.copy(report_html, moved)
    imgs = images_in_chromium(moved)
    assert len(imgs) == 5
    for img in imgs:
        assert img["width"] > 0 and img["ink"] > 0.05, img
