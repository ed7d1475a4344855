"""What a person sees: a short lockstep flight's .rrd in the Rerun web viewer.

`reentry run` records the lunar-return capsule closed loop (sim, guidance, autopilot,
recorder) at 2 Hz to an .rrd; the real viewer binary serves it (`rerun --serve-web`)
and headless Chromium renders it with WebGL on the CPU (tests/system/browser.py). The
test waits, screenshot by screenshot, until the ground track's view shows the flown
path — pixels of its own colour along a good part of the view's width — and the
destination, where the layout puts that view (flightlog/layout.py: the charts' column
and its top row).

Without Chromium the test skips and says why; under CI=true that is a failure (CI
installs it: .ci/run).
"""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest

from flightlog import layout, views
from tests.conftest import BIN
from tests.system.browser import chromium, find_chromium, near_colour, served, wait_for_picture

pytestmark = pytest.mark.timeout(240)

WIDTH, HEIGHT = 1280, 800
TOP_BAR_PX, TIME_PANEL_PX = 36, 40  # the viewer's top bar and collapsed time panel


def _need_chromium() -> None:
    if find_chromium() is not None:
        return
    reason = "no Chromium on PATH (apt-get install -y chromium): the web viewer is not tested"
    if os.environ.get("CI") == "true":
        pytest.fail(reason + " — and CI must test it")
    print(reason)
    pytest.skip(reason)


def map_region(img) -> tuple[slice, slice]:
    """Rows and columns of the ground track's view, from the layout's shares, a few
    pixels in from its edges."""
    w, h = img.size
    col = layout.COLUMN_SHARES[0] / sum(layout.COLUMN_SHARES)
    row = layout.CHART_ROW_SHARES[0] / sum(layout.CHART_ROW_SHARES)
    body = h - TOP_BAR_PX - TIME_PANEL_PX
    return slice(TOP_BAR_PX + 30, TOP_BAR_PX + int(row * body) - 8), slice(8, int(col * w) - 8)


def what_the_map_shows(img) -> dict | None:
    """The flown path's and the destination's pixels in the ground track's view; None
    until the path spans a third of the view's width (the legend's swatch and its
    label are a few dozen columns)."""
    rows, cols = map_region(img)
    crop = img.crop((cols.start, rows.start, cols.stop, rows.stop))
    track = near_colour(crop, views.FLOWN, tol=30)
    dest = near_colour(crop, views.DESTINATION, tol=30)
    columns = len(np.unique(track[:, 1])) if len(track) else 0
    if columns < (cols.stop - cols.start) / 3 or not len(dest):
        return None
    return {"track_px": len(track), "track_columns": columns, "destination_px": len(dest)}


def test_the_web_viewer_shows_the_ground_track(tmp_path):
    _need_chromium()
    rrd = tmp_path / "flight.rrd"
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
            "autopilot",
            "--rrd",
            str(rrd),
            "--mcap",
            str(tmp_path / "flight.mcap"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    with served(str(rrd)) as s, chromium(WIDTH, HEIGHT) as b:
        b.open(s.url)
        img, seen = wait_for_picture(b, what_the_map_shows, timeout_s=90.0)
    shot = tmp_path / "viewer.png"
    img.save(shot)
    print(f"screenshot: {shot} {seen}")
    assert seen is not None, f"the ground track's view shows no flown path: look at {shot}"
