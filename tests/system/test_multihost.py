"""A session across hosts: network namespaces joined through `reentry router`.

    sim host  ── router host ── pilot host (guidance + autopilot)
                     │
                 obs host (recorder + observer)

Every node is a zenoh client of the router (`--router`), on the address of its own
host (tests/system/netns.py: veth pairs, 198.18.0.0/15, torn down at the end).

- lockstep: the flight equals the one-host flight message for message (the lock of
  tests/unit/test_golden_closedloop.py, whose flights equal the bus's bit for bit);
- real time with 20 ± 5 ms on the pilot's link (a userspace relay, tests/system/relay.py:
  the kernel here has no netem): the sim's round trip to the pilot is ≥ 40 ms (the relay
  is in the path), the controls that come more than a tick after their state are counted
  late in sim/status, and the sim keeps its clock;
- the pilot's cable pulled for 5 s, every node on --lease-ms 1000: the sim sees the pilot
  gone (an event), its last command holds; the pilot and guidance sit the cut out (their
  sim-gone grace is longer than it) and rejoin when the cable is back; the recorder's
  MCAP holds the loss and the return.

Under CI=true it runs (CI is root); elsewhere it skips, saying why, when namespaces
cannot be made. The figures measured are printed (`pytest -s`).
"""

import json
import os
import queue
import signal
import threading
import time

import pytest

from flightlog.reader import read_mcap
from reentry.launch import lockstep_options, node_command
from tests import locks
from tests.system import netns
from tests.system.conftest import said_once
from tests.unit.test_golden_closedloop import lock_path

PORT, RELAY_PORT = 7447, 7448
LEASE = "1000"
GRACE_S = "10"  # longer than the cut
CUT_S = 5.0


@pytest.fixture(scope="module")
def hosts():
    why = netns.unavailable()
    if why is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true but no network namespaces here: {why}")
        print(f"skipped: {why}")
        pytest.skip(why)
    with netns.Hosts(["sim", "pilot", "obs"]) as h:
        router = h.start(
            "router",
            "-m",
            "reentry.cli",
            "router",
            "--listen",
            f"tcp/0.0.0.0:{PORT}",
            "--lease-ms",
            LEASE,
        )
        line = router.stdout.readline().decode()
        assert "listening on" in line, line + router.stderr.read().decode()
        yield h


class Lines:
    """A process's stdout, one JSON document a line, read as it comes."""

    def __init__(self, proc):
        self.q: queue.Queue = queue.Queue()
        self.seen: list[dict] = []
        threading.Thread(target=self._read, args=(proc,), daemon=True).start()

    def _read(self, proc):
        for raw in proc.stdout:
            try:
                self.q.put(json.loads(raw))
            except ValueError:
                pass

    def until(self, pred, timeout, what):
        deadline = time.monotonic() + timeout
        for d in self.seen:
            if pred(d):
                return d
        while time.monotonic() < deadline:
            try:
                d = self.q.get(timeout=0.1)
            except queue.Empty:
                continue
            self.seen.append(d)
            if pred(d):
                return d
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def _ep(h, host, port=PORT):
    return ["--router", f"tcp/{h.router_ip(host)}:{port}"]


def _logged(mcap) -> dict[str, list]:
    """The messages of the golden test's topics the recorder logged, each said once."""
    topics = ("sim/state", "guidance/command", "guidance/footprint", "pilot/control")
    return {t: said_once([m for _, _, m in read_mcap(str(mcap), t)]) for t in topics}


def _errors(p) -> str:
    return p.stderr.read().decode(errors="replace")[-3000:] if p.stderr else ""


def test_lockstep_across_hosts_equals_one_host(hosts, tmp_path):
    h, s = hosts, "mh-lock"
    preset, rate = "lunar-return-capsule", 10.0
    g_opts, p_opts = lockstep_options(rate)
    mcap = tmp_path / "lock.mcap"
    watch = h.start("obs", "-m", "tests.system.watch", "--session", s, *_ep(h, "obs"))
    rec = h.start("obs", "-m", *node_command("recorder", s, _ep(h, "obs"), mcap=str(mcap)))
    guid = h.start(
        "pilot", "-m", *node_command("guidance", s, _ep(h, "pilot"), mode="wingrove", **g_opts)
    )
    pilot = h.start(
        "pilot",
        "-m",
        *node_command("pilot", s, _ep(h, "pilot"), pilot="autopilot", pilot_id="pilot-1", **p_opts),
    )
    t0 = time.monotonic()
    sim = h.start(
        "sim",
        "-m",
        *node_command(
            "sim",
            s,
            _ep(h, "sim"),
            preset,
            clock="lockstep",
            rate_hz=rate,
            authority="pilot-1",
            wait_for="recorder,guidance,pilot/pilot-1,observer",
            wait_timeout_s=60,
            json=True,
        ),
    )
    out, err = sim.communicate(timeout=240)
    flight_s = time.monotonic() - t0
    assert sim.returncode == 0, err.decode()[-3000:]
    assert rec.wait(timeout=30) == 0, _errors(rec)
    seen = Lines(watch).until(lambda d: "summary" in d, 30, "the observer's summary")["summary"]
    summary = json.loads(out.decode().strip().splitlines()[-1])
    for p in (guid, pilot):
        p.wait(timeout=30)
    print(
        f"lockstep across hosts: {seen['counts'].get('sim/state')} states in {flight_s:.1f} s, "
        f"outcome {summary['outcome']}"
    )
    got = locks.differences(locks.load(lock_path(preset, "autopilot", "wingrove")), _logged(mcap))
    assert not got, "\n".join(got)
    # the observer on the third host saw every state the recorder logged
    assert seen["counts"]["sim/state"] == len(list(read_mcap(str(mcap), "sim/state")))


def test_realtime_across_a_slow_link_and_a_cut(hosts, tmp_path):
    h, s = hosts, "mh-rt"
    mcap = tmp_path / "rt.mcap"
    lease = {"lease_ms": LEASE}
    relay = h.start(
        "router",
        "-m",
        "tests.system.relay",
        f"{h.router_ip('pilot')}:{RELAY_PORT}",
        f"127.0.0.1:{PORT}",
        "--delay-ms",
        "20",
        "--jitter-ms",
        "5",
    )
    assert relay.stdout.readline().decode().strip() == "relay ready"
    slow = _ep(h, "pilot", RELAY_PORT)
    watch = h.start(
        "obs", "-m", "tests.system.watch", "--session", s, *_ep(h, "obs"), "--lease-ms", LEASE
    )
    lines = Lines(watch)
    h.start("obs", "-m", *node_command("recorder", s, _ep(h, "obs"), mcap=str(mcap), **lease))
    grace = {"sim_gone_grace_s": GRACE_S, **lease}
    guid = h.start("pilot", "-m", *node_command("guidance", s, slow, mode="wingrove", **grace))
    pilot = h.start(
        "pilot",
        "-m",
        *node_command("pilot", s, slow, pilot="autopilot", pilot_id="pilot-1", **grace),
    )
    sim = h.start(
        "sim",
        "-m",
        *node_command(
            "sim",
            s,
            _ep(h, "sim"),
            "lunar-return-capsule",
            clock="realtime",
            authority="pilot-1",
            on_pilot_lost="hold",
            wait_for="recorder,guidance,pilot/pilot-1,observer",
            wait_timeout_s=60,
            json=True,
            **lease,
        ),
    )
    status = lambda pred: lambda d: "status" in d and pred(d["status"])  # noqa: E731

    def event(name, detail=None, after=-1):
        return lambda d: (
            "event" in d
            and d["event"]["event"] == name
            and (detail is None or d["event"]["detail"] == detail)
            and d["event"]["step"] > after
        )

    # a few seconds of flight over the slow link: its round trip, its late controls
    lines.until(status(lambda st: st["step"] > 50), 90, "the flight under way")
    before = lines.until(
        status(lambda st: st["step"] > 250 and st["round_trip_p50_ms"] is not None),
        30,
        "5 s of flight",
    )["status"]
    print(
        "pilot's round trip over 20 ± 5 ms each way: p50 {round_trip_p50_ms:.1f} ms, "
        "p99 {round_trip_p99_ms:.1f} ms, max {round_trip_max_ms:.1f} ms, jitter "
        "{round_trip_jitter_ms:.1f} ms; {controls_late} of {controls_accepted} controls late; "
        "{overruns} overruns".format(**before)
    )
    assert before["round_trip_p50_ms"] >= 40.0, before  # else the relay is not in the path
    assert before["round_trip_p50_ms"] < 200.0, before
    assert before["controls_late"] > 0.5 * before["controls_accepted"], before
    assert before["real_time_factor"] > 0.9, before  # late answers never hold the clock

    # the cable pulled for 5 s
    cut_at = time.monotonic()
    h.link("pilot", up=False)
    lost = lines.until(event("pilot_lost", "pilot-1"), CUT_S, "the sim to see the pilot gone")
    seen_gone_s = time.monotonic() - cut_at
    time.sleep(max(0.0, CUT_S - (time.monotonic() - cut_at)))
    assert pilot.poll() is None and guid.poll() is None, "a node quit during the cut"
    h.link("pilot", up=True)
    back_at = time.monotonic()
    k_lost = lost["event"]["step"]
    lines.until(event("pilot_joined", "pilot-1", k_lost), 15, "the pilot back")
    rejoin_s = time.monotonic() - back_at
    lines.until(event("pilot_heard", after=k_lost), 10, "the pilot's controls again")
    after = lines.until(
        status(lambda st: st["controls_accepted"] > before["controls_accepted"] + 100),
        15,
        "controls after the return",
    )["status"]
    print(
        f"cut {CUT_S:g} s: the sim saw the pilot gone after {seen_gone_s:.1f} s, "
        f"the pilot back {rejoin_s:.1f} s after the cable"
    )
    assert lost["event"]["detail"] == "pilot-1"
    lines.until(event("control_held", after=k_lost - 1), 1, "its last command held")
    assert after["pilot_id"] == "pilot-1" and not after["pilot_silent"]

    sim.send_signal(signal.SIGINT)
    out, err = sim.communicate(timeout=30)
    assert sim.returncode == 0, err.decode()[-3000:]
    summary = json.loads(out.decode().strip().splitlines()[-1])
    assert summary["status"]["real_time_factor"] > 0.9, summary["status"]
    # the MCAP on the third host holds the loss and the return
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not _closed(mcap):
        time.sleep(0.2)
    events = [(m.event, m.detail) for _, _, m in read_mcap(str(mcap), "sim/event")]
    i = events.index(("pilot_lost", "pilot-1"))
    assert ("pilot_joined", "pilot-1") in events[i:], events
    relay.send_signal(signal.SIGTERM)
    print("relay:", relay.stdout.readline().decode().strip())


def _closed(mcap) -> bool:
    try:
        with open(mcap, "rb") as f:
            f.seek(-8, 2)
            return f.read(8) == b"\x89MCAP0\r\n"
    except OSError:
        return False
