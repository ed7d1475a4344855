"""`reentry fly --web` flown from headless Chromium: real nodes, a real browser.

A flight of the lecture's glider in real time, its station on a free port, its bus
secured (`--secure`: TLS links, passwords and the ACL of `reentry secure-setup`, the
tabs with the console's credentials); a test peer on the bus (tests/system/conftest.py
`Observer`, with the observer's) hears what the sim, guidance and the tabs say; pages
are driven over the DevTools pipe (tests/system/browser.py), keys typed as a keyboard
types them, a gamepad emulated by a script that stands in for `navigator.getGamepads`.

One Chromium serves the module, and one flight at a time flies in it. The tests that
leave their flight flying share one, its pilot's tab (pilot-1, holding control) open
from the start; each test opens the other tabs it needs and closes them, and reads
nothing another test made (the controls said since it began, what its own tabs show
or send). Before each test the shared flight is checked (flying, pilot-1 in control)
and replaced by a new one if it is not; the test that ends a flight flies one of its
own. So each test passes alone, and in any order:

- the page draws the footprint and the instruments: the lines' labels are the α and σ
  of the footprint message, the altitude shown is that of the sim/state it names, and
  within one tick of the tape it stands on (screenshot out/station-pilot.png);
- keys change the commanded α and σ on the bus, and so does the emulated gamepad;
- a second tab is its own pilot on the bus, flies once control is handed to it;
  an observer tab cannot fly (screenshot out/station-observer.png);
- a frozen tab (a hidden one draws nothing) is sent nothing: its frames are held, the
  others fly on, and back it draws the latest;
- a station bound beyond loopback refuses a wrong token, and serves the right one;
- closing the pilot's tab leaves control to the standby autopilot, and a new tab takes
  it back (`a`); Ctrl-C stops every node, and the flight log holds the tabs' controls.

Without Chromium the tests skip and say why; under CI=true that is a failure (CI
installs it: .ci/run).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
import urllib.error
import urllib.request
import uuid
from contextlib import ExitStack, contextmanager
from pathlib import Path

import pytest

from contract import sessions
from flightlog.reader import read_mcap
from tests.conftest import BIN
from tests.system.browser import BrowserError, chromium, find_chromium
from tests.system.conftest import Observer, Output, interrupt, nodes_left, until

pytestmark = pytest.mark.timeout(300)

ROOT = Path(__file__).resolve().parents[2]
SHOTS = ROOT / "out"
WIDTH, HEIGHT = 1600, 1000
FAKE_GAMEPAD = """
window.__pad = {id: "emulated test pad", index: 0, connected: true, mapping: "standard",
  timestamp: 0, axes: [0, 0, 0, 0],
  buttons: Array.from({length: 16}, () => ({pressed: false, touched: false, value: 0}))};
Object.defineProperty(navigator, "getGamepads",
  {configurable: true, value: () => [window.__pad, null, null, null]});
"""
PAD_AT_REST = (
    "window.__pad.axes = [0, 0, 0, 0]; window.__pad.buttons.forEach((b, i) => "
    "{ window.__pad.buttons[i] = {pressed: false, touched: false, value: 0}; })"
)


def _need_chromium() -> None:
    if find_chromium() is not None:
        return
    reason = "no Chromium on PATH (apt-get install -y chromium): the station is not tested"
    if os.environ.get("CI") == "true":
        pytest.fail(reason + " — and CI must test it")
    print(reason)
    pytest.skip(reason)


class Flight:
    """One `reentry fly --web` and the test's peer on its bus; `fly()` opens its pilot's tab
    (pilot-1, the emulated gamepad in it) and waits until that tab flies."""

    def __init__(self, tmp: Path, browser):
        self.browser = browser
        self.pilot = None
        self.bus = None
        self.session = f"web-{uuid.uuid4().hex[:8]}"
        self.run_dir, self.out, self.creds = tmp / "run", tmp / "out", tmp / "creds"
        self.env = dict(os.environ, REENTRY_RUNTIME_DIR=str(self.run_dir), PYTHONUNBUFFERED="1")
        r = subprocess.run(
            [BIN, "secure-setup", str(self.creds)], capture_output=True, text=True, timeout=60
        )
        assert r.returncode == 0, r.stderr
        self.proc = subprocess.Popen(
            [BIN, "fly", "etkin-glider-earth", "--web", "--port", "0", "--no-rrd"]
            + ["--session", self.session, "--out", str(self.out), "--secure", str(self.creds)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=self.env,
            start_new_session=True,
        )
        self.output = Output(self.proc.stdout)
        try:
            self.url = until(lambda: self.output.find(r"station: (http://\S+/)\s*$"), 90, 0.1)
            assert self.url, "no station URL printed:\n" + self.output.text()[-3000:]
            os.environ["REENTRY_RUNTIME_DIR"] = str(self.run_dir)
            try:
                eps = sessions.connect_endpoints(sessions.read(self.session))
            finally:
                del os.environ["REENTRY_RUNTIME_DIR"]
            assert all(ep.startswith("tls/") for ep in eps), eps
            self.bus = Observer(self.session, eps, zenoh_config=str(self.creds / "observer.json5"))
        except BaseException:
            interrupt(self.proc, timeout=90)
            raise

    def fly(self, timeout=60.0) -> None:
        self.pilot = self.browser.new_tab(WIDTH, HEIGHT)
        self.pilot.before_each_page(FAKE_GAMEPAD)
        self.pilot.open(self.url)
        assert until(lambda: self.holder() == "pilot-1", timeout), (
            f"pilot-1 never held control (holder {self.holder()})"
        )
        _wait_page(self.pilot, "s.last && s.last.state && s.last.role === 'PILOT'", timeout)
        # the test's peer hears the station's controls over a link of its own, found by
        # gossip: the tests read that link, so it must exist before they do
        assert until(lambda: _controls_of(self, "pilot-1", 0.0), 20), (
            "the test's peer never heard the station's pilot/control"
        )

    def flying(self) -> str:
        """'' while the flight is as its tests leave it (running, pilot-1 in control and
        its page showing it), else what is not."""
        if self.proc.poll() is not None:
            return f"fly ended ({self.proc.returncode})"
        if self.holder() != "pilot-1":
            return f"control is with {self.holder()}"
        try:
            role = _page(self.pilot, "s.last && s.last.role")
        except BrowserError as e:
            return f"the pilot's tab: {e}"
        return "" if role == "PILOT" else f"the pilot's tab shows {role}"

    def states(self):
        return [m for _, m in self.bus.of("sim/state") if m is not None]

    def latest_state(self, timeout=20.0):
        assert until(lambda: self.states(), timeout), "no sim/state on the bus"
        return self.states()[-1]

    def holder(self):
        st = [m for _, m in self.bus.of("sim/status") if m is not None]
        return st[-1].pilot_id if st else None

    def pilots(self):
        st = [m for _, m in self.bus.of("sim/status") if m is not None]
        return list(st[-1].pilots or []) if st else []

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout=90)
        finally:
            self.close_bus()

    def close_bus(self) -> None:
        if self.bus is not None:
            self.bus.close()
            self.bus = None

    def end(self) -> None:
        """Its pilot's tab closed, every node stopped, the bus closed, whatever is left."""
        try:
            if self.pilot is not None:
                self.pilot.close()
        except BrowserError:
            pass  # closed already
        finally:
            interrupt(self.proc, timeout=90)
            self.close_bus()


class Flights:
    """The module's Chromium and its flights, one flying at a time."""

    def __init__(self, tmp_path_factory, browser):
        self.tmp, self.browser = tmp_path_factory, browser
        self.current: Flight | None = None

    def _new(self) -> Flight:
        f = Flight(self.tmp.mktemp("station"), self.browser)
        try:
            f.fly()
        except BaseException:
            f.end()
            raise
        return f

    def shared(self) -> Flight:
        """The flight the tests share: this one if it is as they leave it, else a new one."""
        if self.current is not None:
            wrong = self.current.flying()
            if not wrong:
                return self.current
            print(f"the shared flight {self.current.session}: {wrong}; a new one")
            self.end()
        self.current = self._new()
        return self.current

    def own(self) -> Flight:
        """A new flight for one test alone (the shared one ended first: one flies at a time)."""
        self.end()
        return self._new()

    def end(self) -> None:
        if self.current is not None:
            f, self.current = self.current, None
            f.end()


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    _need_chromium()
    with chromium(WIDTH, HEIGHT) as b:
        fl = Flights(tmp_path_factory, b)
        try:
            yield fl
        finally:
            fl.end()


@pytest.fixture
def flight(flights):
    """The shared flight, its pilot-1 in control."""
    return flights.shared()


@pytest.fixture
def own_flight(flights):
    """A flight of the test's own, which it may end; ended after the test whatever happens."""
    f = flights.own()
    try:
        yield f
    finally:
        f.end()


@contextmanager
def _tab(flight, url=None, width=WIDTH, height=HEIGHT):
    """A new tab (a window of its own) on `url` (the flight's station), closed after."""
    tab = flight.browser.new_tab(width, height)
    try:
        tab.open(url or flight.url)
        yield tab
    finally:
        tab.close()


def _page(tab, expr):
    return tab.evaluate(f"(() => {{ const s = window.station; return {expr}; }})()")


def _wait_page(tab, expr, timeout=30.0, what=""):
    v = until(lambda: _page(tab, expr), timeout, 0.2)
    assert v, f"the page never showed {what or expr}"
    return v


def _labels(tab):
    return tab.evaluate(
        "Array.from(document.querySelectorAll('#footprint text.line-label'))"
        ".map(t => [t.classList[1], t.textContent, Number(t.dataset.valueDeg)])"
    )


def _valid_rows(fp):
    """The α and σ values whose line has two neighbouring valid landings (what is drawn)."""
    na, nb = len(fp.alphas_deg), len(fp.banks_deg)
    ok = [not (fl & 9) for fl in fp.flags]  # FLAG_SKIP | FLAG_NO_LANDING
    alphas = [
        a
        for ia, a in enumerate(fp.alphas_deg)
        if any(ok[ia * nb + k] and ok[ia * nb + k + 1] for k in range(nb - 1))
    ]
    banks = [
        b
        for ib, b in enumerate(fp.banks_deg)
        if any(ok[k * nb + ib] and ok[(k + 1) * nb + ib] for k in range(na - 1))
    ]
    return alphas, banks


def test_the_page_draws_the_footprint_and_the_instruments(flight):
    p = flight.pilot
    _wait_page(p, "s.fp && s.labels.length > 0 && s.last.state", 60, "a footprint and a state")
    assert _page(p, "s.last.role") == "PILOT" and _page(p, "s.last.me") == "pilot-1"
    # the labels drawn are those of the footprint message the page drew, from the bus
    step = _page(p, "s.fp.step")
    fps = until(
        lambda: [m for _, m in flight.bus.of("guidance/footprint") if m and m.step == step], 10
    )
    assert fps, f"the footprint of step {step} was not heard on the bus"
    alphas, banks = _valid_rows(fps[0])
    drawn = _labels(p)
    for kind, text, value in drawn:
        sym = "α" if kind == "alpha" else "σ"
        number = float(text.replace(sym, "").replace("°", "").strip())
        assert text.startswith(sym) and abs(number - value) < 0.05 + 1e-9, (kind, text, value)
    assert sorted(v for k, _, v in drawn if k == "alpha") == pytest.approx(sorted(alphas))
    assert sorted(v for k, _, v in drawn if k == "bank") == pytest.approx(sorted(banks))
    # the altitude shown is that of the state it names, within one tick of the tape
    shown = p.evaluate(
        "(() => { const r = document.getElementById('alt-readout'); return [r.textContent, "
        "Number(r.dataset.tNs), Array.from(document.querySelectorAll('#alt-tape text.tick'))"
        ".map(t => Number(t.dataset.value))]; })()"
    )
    text, t_ns, ticks = shown
    same = until(lambda: [s for s in flight.states() if s.t_ns == t_ns], 5)
    assert same, f"no sim/state of t_ns {t_ns} on the bus"
    alt_km = same[0].alt_m / 1000.0
    assert abs(float(text.replace(",", "")) - alt_km) <= 0.05 + 1e-9, (text, alt_km)
    spacing = min(b - a for a, b in zip(ticks, ticks[1:]))
    assert min(abs(t - alt_km) for t in ticks) <= spacing, (ticks, alt_km)
    # the instruments, the legend, the warnings and the ground track are there
    _wait_page(p, "s.last.status && s.last.command", 10, "the sim's status and guidance")
    body = p.evaluate("document.body.innerText")
    for word in ("LOAD", "HEAT RATE", "TEMP", "TO GO", "MISS", "reachable area",
                 "constant angle of attack α", "constant roll angle σ", "destination",
                 "control: pilot-1", "km flown", "realtime"):  # fmt: skip
        assert word in body, word
    assert _page(p, "document.querySelectorAll('#groundmap path.track').length") == 1
    # frames come at the server's rate (15 Hz) as drawn by the page: the median of a few
    # windows of a second, on a loaded machine
    rates = []
    for _ in range(3):
        n0 = _page(p, "s.drawn")
        time.sleep(1.0)
        rates.append(_page(p, "s.drawn") - n0)
    print(f"frames drawn per second: {rates}; a frame's script {_page(p, 's.drawMs'):.1f} ms")
    assert sorted(rates)[1] >= 5, rates
    SHOTS.mkdir(exist_ok=True)
    p.screenshot().save(SHOTS / "station-pilot.png")


def _cmd_reaches(flight, alpha=None, bank=None, timeout=15.0):
    def ok():
        s = flight.states()[-1]
        a_ok = alpha is None or abs(s.alpha_cmd_deg - alpha) < 1e-9
        b_ok = bank is None or abs(s.bank_cmd_deg - bank) < 1e-9
        return a_ok and b_ok

    return until(ok, timeout, 0.05)


def _hand_over(flight, tab, me, to):
    """`h` in `tab` (pilot `me`, holding control) once its page lists `to` as the only other
    pilot console (`h` gives control to the first in the sim's list); `to` holds it after."""
    others = (
        f"s.last.status.pilots.filter(p => p !== {json.dumps(me)} && p !== s.last.autopilot_id)"
    )
    _wait_page(tab, f"s.last.status && {others}.join() === {json.dumps(to)}", 10, f"{to} listed")
    tab.press("h")
    assert until(lambda: flight.holder() == to, 10), flight.holder()


def _controls_of(flight, pilot_id, since):
    return [
        m for tm, m in flight.bus.of("pilot/control") if m and m.pilot_id == pilot_id and tm > since
    ]


def test_keys_move_the_commanded_trim_on_the_bus(flight):
    p = flight.pilot
    t0 = time.monotonic()

    def controls():
        return _controls_of(flight, "pilot-1", t0)

    # the test's peer hears the station's controls over its own link, found by gossip
    assert until(controls, 20), "the test's peer never heard the station's pilot/control"
    s0 = flight.latest_state()
    a0, b0 = s0.alpha_cmd_deg, s0.bank_cmd_deg
    for _ in range(4):
        p.press("ArrowUp")
    for _ in range(3):
        p.press("ArrowRight")
    assert _cmd_reaches(flight, a0 + 2.0, b0 + 6.0), (a0, b0, flight.states()[-1])
    # the sim's state can come in before the control it answers: two links, two senders
    assert until(lambda: any(abs(m.alpha_deg - (a0 + 2.0)) < 1e-9 for m in controls()), 5)
    p.press("ArrowRight", shift=True)  # ×5
    assert _cmd_reaches(flight, bank=b0 + 16.0)
    p.press("r")  # reverse σ
    assert _cmd_reaches(flight, bank=-(b0 + 16.0))
    # the page shows the command it sent, as the sim flies it
    _wait_page(p, f"Math.abs(s.last.state.bank_cmd_deg - {-(b0 + 16.0)}) < 1e-9", 10)


def test_an_emulated_gamepad_flies_too(flight):
    p = flight.pilot
    try:
        _wait_page(p, "s.gamepad === 'emulated test pad'", 5, "the gamepad")
        assert "emulated test pad" in p.evaluate("document.getElementById('gamepad').textContent")
        s0 = flight.latest_state()
        # stick back and right: α up, σ right, at a rate, for about a second
        p.evaluate("window.__pad.axes = [0.6, 0.8, 0, 0]")
        time.sleep(1.0)
        p.evaluate("window.__pad.axes = [0, 0, 0, 0]")
        time.sleep(0.5)
        s1 = flight.latest_state()
        assert s1.alpha_cmd_deg > s0.alpha_cmd_deg + 0.5, (s0.alpha_cmd_deg, s1.alpha_cmd_deg)
        assert s1.bank_cmd_deg > s0.bank_cmd_deg + 2.0, (s0.bank_cmd_deg, s1.bank_cmd_deg)
        # inside the deadband the stick commands nothing
        p.evaluate("window.__pad.axes = [0.1, -0.1, 0, 0]")
        time.sleep(0.6)
        s2 = flight.latest_state()
        assert (s2.alpha_cmd_deg, s2.bank_cmd_deg) == (s1.alpha_cmd_deg, s1.bank_cmd_deg)
        # button A reverses the bank
        p.evaluate("window.__pad.buttons[0] = {pressed: true, touched: true, value: 1}")
        assert _cmd_reaches(flight, bank=-s2.bank_cmd_deg)
    finally:
        p.evaluate(PAD_AT_REST)


def test_a_second_tab_is_its_own_pilot_and_an_observer_cannot_fly(flight):
    with ExitStack() as tabs:
        second = tabs.enter_context(_tab(flight))
        _wait_page(second, "s.last && s.last.state", 30)
        two = _page(second, "s.last.me")
        assert re.fullmatch(r"pilot-\d+", two) and two != "pilot-1", two
        assert _page(second, "s.last.role") == "OBSERVER"  # pilot-1 holds control
        assert until(lambda: two in flight.pilots(), 10), flight.pilots()
        watcher = tabs.enter_context(_tab(flight, flight.url + "?role=observer"))
        _wait_page(watcher, "s.last && s.last.state && s.fp", 30)
        assert _page(watcher, "s.last.observer") is True
        me = _page(watcher, "s.last.me")
        before = flight.latest_state().alpha_cmd_deg
        for key in ("ArrowUp", "ArrowUp", "t", "a"):
            watcher.press(key)
        _wait_page(watcher, "s.last.note.startsWith('observer')", 10, "the observer's refusal")
        time.sleep(0.5)
        assert flight.latest_state().alpha_cmd_deg == before
        assert not [m for _, m in flight.bus.of("pilot/control") if m and m.pilot_id == me]
        assert not [m for _, m in flight.bus.of("sim/command") if m and m.pilot_id == me]
        # the second tab cannot fly either until pilot-1 hands control over (h)
        second.press("ArrowUp")
        _wait_page(second, "s.last.note.startsWith('control is with pilot-1')", 10)
        _hand_over(flight, flight.pilot, "pilot-1", two)
        _wait_page(second, "s.last.role === 'PILOT'", 10)
        a0 = flight.latest_state().alpha_cmd_deg
        second.press("ArrowDown")
        assert _cmd_reaches(flight, a0 - 0.5)
        assert until(lambda: _controls_of(flight, two, 0.0), 5)
        _hand_over(flight, second, two, "pilot-1")  # and back
        SHOTS.mkdir(exist_ok=True)
        watcher.screenshot().save(SHOTS / "station-observer.png")


def test_a_frozen_tab_is_sent_nothing_and_shows_the_latest_when_back(flight):
    with _tab(flight, flight.url + "?role=observer") as w:
        _wait_page(w, "s.last && s.last.state && s.last.server", 30, "frames")
        w.call("Page.setWebLifecycleState", state="frozen")
        n_pilot = _page(flight.pilot, "s.drawn")
        time.sleep(2.0)
        # the others fly on
        assert _page(flight.pilot, "s.drawn") > n_pilot + 5
        drawn0, held0 = _page(w, "[s.drawn, s.last.server.held]")
        w.call("Page.setWebLifecycleState", state="active")
        # frozen, a page is hidden too; headless Chromium shows it again as focused
        w.call("Emulation.setFocusEmulationEnabled", enabled=True)
        t_back = flight.latest_state().t_ns * 1e-9
        # what was in flight is drawn first, then the latest: nothing was queued for it. A
        # frame the page has drawn since (its count past that when frozen) shows the latest
        # state, however long a loaded machine takes to draw again
        latest = f"s.drawn > {drawn0} && s.last.state.t_s >= {t_back - 0.5}"
        back = until(lambda: _page(w, f"{latest} && [s.last.server.held]"), 60, 0.2)
        seen = _page(w, "[s.drawn, s.last.state.t_s, document.visibilityState]")
        assert back, f"the page never drew the latest state ({t_back:.1f} s): {seen}"
        held = back[0] - held0
        print(f"frames held for a tab frozen 2 s: {held}; drawn back: {seen[0] - drawn0}")
        assert held >= 10, held


def test_a_station_bound_beyond_loopback_needs_its_token(flight):
    proc = subprocess.Popen(
        [BIN, "station", "--session", flight.session, "--bind", "0.0.0.0", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env=dict(flight.env, REENTRY_ZENOH_CONFIG=str(flight.creds / "console.json5")),
    )
    try:
        out = Output(proc.stdout)
        url = until(lambda: out.find(r"station: (http://\S+)\s*$"), 60, 0.1)
        assert url and "?token=" in url, out.text()
        port, token = re.search(r":(\d+)/\?token=(\S+)", url).groups()
        base = f"http://127.0.0.1:{port}"
        for path in ("/", "/?token=wrong", "/ws?token=wrong"):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(base + path, timeout=10)
            assert e.value.code == 403, path
        with urllib.request.urlopen(f"{base}/?token={token}", timeout=10) as r:
            assert r.status == 200 and b"station.js" in r.read()
        with _tab(flight, f"{base}/?token=wrong", 1024, 700) as tab:
            assert "wrong or missing token" in tab.evaluate("document.body.innerText")
            tab.open(f"{base}/?token={token}")
            _wait_page(tab, "s.last && s.last.state", 30, "frames through the token")
            assert re.fullmatch(r"web-[0-9a-f]{3}-1", _page(tab, "s.last.me"))
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0


def test_closing_the_pilots_tab_leaves_control_to_the_autopilot(own_flight):
    flight = own_flight
    with ExitStack() as tabs:
        # a second pilot, which flies a moment (its controls are in the flight log) and
        # watches
        second = tabs.enter_context(_tab(flight))
        _wait_page(second, "s.last && s.last.state", 30)
        assert _page(second, "s.last.me") == "pilot-2"
        _hand_over(flight, flight.pilot, "pilot-1", "pilot-2")
        assert until(lambda: _controls_of(flight, "pilot-2", 0.0), 5)
        _hand_over(flight, second, "pilot-2", "pilot-1")
        assert flight.holder() == "pilot-1"
        flight.pilot.close()
        assert until(lambda: flight.holder() == "autopilot", 15), flight.holder()
        t = time.monotonic()
        assert until(lambda: _controls_of(flight, "autopilot", t), 10)
        _wait_page(second, "s.last.role === 'AUTOPILOT'", 10)
        # the pilot comes back (a new tab: a new id) and takes control from the autopilot
        back = tabs.enter_context(_tab(flight))
        _wait_page(back, "s.last && s.last.role === 'AUTOPILOT' && s.last.state", 30)
        me = _page(back, "s.last.me")
        assert me not in ("pilot-1", "pilot-2"), me
        back.press("a")
        assert until(lambda: flight.holder() == me, 10), flight.holder()
        _wait_page(back, "s.last.role === 'PILOT'", 10)
        a0 = flight.latest_state().alpha_cmd_deg
        back.press("ArrowUp")
        assert _cmd_reaches(flight, a0 + 0.5), (a0, flight.states()[-1].alpha_cmd_deg)
        rc = flight.stop()
    assert rc == 0, flight.output.text()[-3000:]
    assert until(lambda: nodes_left(flight.session) == [], 30, 0.2), nodes_left(flight.session)
    assert "flight log" in flight.output.text()
    mcap = flight.out / f"{flight.session}.mcap"
    ctl = {m.pilot_id for _, _, m in read_mcap(str(mcap), "pilot/control")}
    assert {"pilot-1", "pilot-2", "autopilot", me} <= ctl, ctl
    doc = flight.run_dir / f"{flight.session}.json"
    assert not doc.exists()
