"""`reentry fly` in a real terminal (tmux, 80 × 24): it starts, draws the
instruments and the footprint, takes keys (the control change reaches the
flight log), a second console attaches by session id as an observer, `q`
quits, and afterwards no node is left and the MCAP reads back."""

import json
import os
import re
import shutil
import subprocess
import time
import uuid

import pytest

from flightlog.reader import read_mcap
from tests.conftest import BIN
from tests.system.conftest import until

pytestmark = pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux")
NODES = r"-m (simnode\.sim|flightlog\.recorder|guidance_node\.node|pilot_node\.node) "


class Tmux:
    """A private tmux server (its own socket): only this test's windows live there."""

    def __init__(self, name):
        self.sock = name

    def __call__(self, *args, check=True):
        return subprocess.run(
            ["tmux", "-L", self.sock, *args],
            capture_output=True,
            text=True,
            check=check,
            timeout=30,
        )

    def screen(self, target):
        return self("capture-pane", "-p", "-t", target).stdout

    def fly(self, command):
        """`command` (a `reentry fly` line) in window "fly" of an 80 × 24 session; returns
        the screen once the instruments are up."""
        self("new-session", "-d", "-s", "fly", "-x", "80", "-y", "24", command)
        return self.wait_for("fly", lambda s: "PILOT" in s and "ALT" in s and "cmd" in s)

    def wait_for(self, target, pred, timeout=90.0):
        deadline = time.monotonic() + timeout
        text = ""
        while time.monotonic() < deadline:
            text = self.screen(target)
            if pred(text):
                return text
            time.sleep(0.25)
        raise AssertionError(f"timed out; screen was:\n{text}")


def _nodes_left(session):
    """Pids of this session's node processes (pgrep: 0 found, 1 none, else an error)."""
    r = subprocess.run(
        ["pgrep", "-f", "--", NODES + f".*{session}"], capture_output=True, text=True
    )
    assert r.returncode in (0, 1), r.stderr
    return r.stdout.split()


def _alpha_cmd(screen):
    m = re.search(r"α\s+[\d.]+° cmd\s+([\d.]+)", screen)
    return float(m.group(1)) if m else None


def test_fly_in_tmux(tmp_path):
    session = f"tmux-{uuid.uuid4().hex[:8]}"
    run_dir, out = tmp_path / "run", tmp_path / "out"
    env = f"REENTRY_RUNTIME_DIR={run_dir}"
    tm = Tmux(f"reentry-test-{session}")
    fly = (
        f"{env} {BIN} fly etkin-glider-earth --clock scaled:4 --session {session} "
        f"--out {out}; echo FLY-EXIT $?; sleep 120"
    )
    try:
        screen = tm.fly(fly)
        assert "REENTRY etkin-glider-earth" in screen
        for word in (
            "SPEED",
            "mph",
            "LOAD",
            "HEAT",
            "TEMP",
            "TO GO",
            "PHASE",
            "T+",
            "q quit",
            "a autopilot",
        ):
            assert word in screen, word
        assert all(len(line) <= 80 for line in screen.splitlines())
        # guidance comes up: the footprint is drawn (destination X, the boundary)
        screen = tm.wait_for("fly", lambda s: "X" in s and "#" in s and "rec" in s)

        # the session file lets a second console attach by id alone; it only watches
        doc = json.loads((run_dir / f"{session}.json").read_text())
        assert {"sim", "recorder", "guidance", "autopilot", "console"} <= set(doc["endpoints"])
        tm(
            "new-window",
            "-t",
            "fly",
            "-n",
            "second",
            f"{env} {BIN} console --session {session}; echo CONSOLE-EXIT $?; sleep 120",
        )
        tm.wait_for("fly:second", lambda s: "OBSERVER" in s and "ALT" in s)

        a0 = _alpha_cmd(tm.screen("fly:0"))
        assert a0 is not None
        for _ in range(4):
            tm("send-keys", "-t", "fly:0", "Up")
            time.sleep(0.1)
        tm.wait_for("fly:0", lambda s: _alpha_cmd(s) == a0 + 2.0, timeout=30)
        # the observer's display follows the sim's command too
        tm.wait_for("fly:second", lambda s: _alpha_cmd(s) == a0 + 2.0, timeout=30)

        tm("send-keys", "-t", "fly:0", "q")
        screen = tm.wait_for("fly:0", lambda s: "FLY-EXIT" in s, timeout=90)
        assert "FLY-EXIT 0" in screen and "flight log" in screen
        assert _nodes_left(session) == []
        assert not (run_dir / f"{session}.json").exists()
        tm("send-keys", "-t", "fly:second", "q")
        tm.wait_for("fly:second", lambda s: "CONSOLE-EXIT 0" in s, timeout=30)
    finally:
        tm("kill-server", check=False)

    mcap, rrd = out / f"{session}.mcap", out / f"{session}.rrd"
    assert mcap.exists() and rrd.exists() and os.path.getsize(rrd) > 0
    ctl = [m for _, _, m in read_mcap(str(mcap), "pilot/control")]
    mine = [m for m in ctl if m.pilot_id == "pilot-1"]
    assert mine and any(m.alpha_deg == a0 + 2.0 for m in mine)  # the keys reached the log
    states = [m for _, _, m in read_mcap(str(mcap), "sim/state")]
    assert len(states) > 100 and any(abs(s.alpha_cmd_deg - (a0 + 2.0)) < 1e-9 for s in states)
    assert all(m.pilot_id != "autopilot" for m in ctl)  # the standby stayed quiet


def test_terminal_closed_stops_the_nodes_in_order(tmp_path):
    """The terminal goes away mid-flight (tmux killed: a hang-up): `reentry fly`
    stops its nodes as on q, and the MCAP is complete (its summary reads back
    without recovery)."""
    from mcap.reader import make_reader

    session = f"hup-{uuid.uuid4().hex[:8]}"
    out = tmp_path / "out"
    tm = Tmux(f"reentry-test-{session}")
    try:
        tm.fly(
            f"REENTRY_RUNTIME_DIR={tmp_path} {BIN} fly etkin-glider-earth --clock scaled:4 "
            f"--session {session} --out {out} --no-rrd"
        )
        # mid-flight: the instruments can be up 0.15 s after the sim starts (a fresh run
        # logged 87 messages by then); 1 s more is ~200 states at scaled:4
        time.sleep(1.0)
    finally:
        tm("kill-server", check=False)
    assert until(lambda: _nodes_left(session) == [], 60, poll_s=0.2), _nodes_left(session)
    with open(out / f"{session}.mcap", "rb") as f:
        stats = make_reader(f).get_summary().statistics
    assert stats.message_count > 100
