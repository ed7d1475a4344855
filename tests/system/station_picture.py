"""The README's picture of the browser station, taken from a real flight.

    python -m tests.system.station_picture docs/station.png [--scenario etkin-glider-earth]
        [--clock scaled:8] [--at-s 420] [--size 1600x1000]

starts `reentry fly SCENARIO --web` on a free port, opens the station in headless
Chromium (tests/system/browser.py), hands control to the standby autopilot (`a`) so
that the flight follows guidance, takes it back (`a` again) at sim time AT_S, and
saves the page once it has drawn the footprint that followed.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import threading
import time

from tests.conftest import BIN
from tests.system.browser import BrowserError, chromium
from tests.system.conftest import interrupt


def _url(proc, timeout_s: float) -> str | None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline().decode(errors="replace")
        if not line:
            return None
        m = re.search(r"station: (http://\S+/)\s*$", line)
        if m:
            return m.group(1)
    return None


def _page(tab, expr: str):
    return tab.evaluate(f"(() => {{ const s = window.station; return {expr}; }})()")


def _until(tab, expr: str, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if _page(tab, expr):
            return True
        time.sleep(0.25)
    return False


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("png")
    ap.add_argument("--scenario", default="etkin-glider-earth")
    ap.add_argument("--clock", default="scaled:8")
    ap.add_argument("--at-s", type=float, default=420.0, help="sim time of the picture")
    ap.add_argument("--size", default="1600x1000", help="WIDTHxHEIGHT in pixels")
    args = ap.parse_args(argv)
    w, h = (int(x) for x in args.size.lower().split("x"))
    out = tempfile.mkdtemp(prefix="reentry-station-picture-")
    proc = subprocess.Popen(
        [BIN, "fly", args.scenario, "--web", "--port", "0", "--clock", args.clock]
        + ["--no-rrd", "--out", out],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
        start_new_session=True,
    )
    try:
        url = _url(proc, 120.0)
        if url is None:
            print("station picture: `reentry fly --web` printed no URL", file=sys.stderr)
            return 1
        # the nodes' output, read and dropped: a full pipe would stop `reentry fly`
        threading.Thread(target=proc.stdout.read, daemon=True).start()
        with chromium(w, h) as b:
            tab = b.first
            tab.open(url)
            if not _until(tab, "s.last && s.last.role === 'PILOT'", 60):
                raise BrowserError("the page never held control")
            tab.press("a")  # the autopilot flies guidance's trims
            if not _until(tab, f"s.last.state && s.last.state.t_s >= {args.at_s}", 600):
                raise BrowserError(f"the flight never reached T+{args.at_s:g} s")
            tab.press("a")  # and the pilot takes control back
            _until(tab, "s.last.role === 'PILOT'", 10)
            step = _page(tab, "s.fp.step")
            _until(tab, f"s.fp.step > {step}", 10)
            time.sleep(0.5)
            tab.screenshot().save(args.png, optimize=True)
        print(args.png)
        return 0
    except BrowserError as e:
        print(f"station picture: {e}", file=sys.stderr)
        return 1
    finally:
        interrupt(proc, timeout=60)


if __name__ == "__main__":
    sys.exit(main())
