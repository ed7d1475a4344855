"""Guidance on the bus: the autopilot closes the loop to the destination;
guidance killed mid-run → the sim and the autopilot go on, holding; guidance
restarted → resumes."""

import json
import signal
import subprocess
import time

import numpy as np

from contract import messages as M
from tests.conftest import BIN
from tests.system.conftest import Observer, wait_for


def _run(*extra, scenario="etkin-glider-earth"):
    r = subprocess.run(
        [
            BIN,
            "run",
            scenario,
            "--clock",
            "lockstep",
            "--rate-hz",
            "10",
            "--pilot",
            "autopilot",
            "--json",
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_autopilot_lands_on_the_destination_deterministically():
    """Nominal glider, destination inside the footprint: miss < 1 km (measured
    2 m), load never above the limit; two lockstep runs are identical."""
    a, b = _run(), _run()
    assert a["outcome"] == "landed" and a["miss_m"] < 1000.0
    assert a["peak_load_g"] < 10.0 and a["limits_exceeded"] == {}
    for k in ("miss_m", "landing_lat_deg", "landing_lon_deg", "peak_load_g", "time_of_flight_s"):
        assert a[k] == b[k], k


def test_autopilot_lands_the_capsule_on_its_destination():
    """The capsule flies at trim α and steers by bank alone (Wingrove mode:
    the constant |σ| that matches the range, the sign reversed when the other
    sign's landing comes within the lateral lead of the destination): to its
    preset destination (well inside its footprint) miss < 1 km (measured 553 m
    in-process, 2 reversals), within 10 g."""
    c = _run(scenario="lunar-return-capsule")
    assert c["outcome"] == "landed" and c["miss_m"] < 1000.0
    assert c["limits_exceeded"] == {}


def test_predictor_corrector_over_the_bus():
    """The bank predictor-corrector with its reversals, as processes in
    lockstep: the capsule lands within 1 km (measured 30 m in-process), within 10 g, and
    the run is deterministic like the other mode."""
    a = _run("--guidance-mode", "predictor-corrector", scenario="lunar-return-capsule")
    assert a["outcome"] == "landed" and a["miss_m"] < 1000.0 and a["limits_exceeded"] == {}
    b = _run("--guidance-mode", "predictor-corrector", scenario="lunar-return-capsule")
    assert a["miss_m"] == b["miss_m"]


def test_guidance_killed_and_restarted(procs, session_net):
    session, ep = session_net
    obs = Observer(session, ep)
    try:
        sim = procs(
            "simnode.sim",
            "etkin-glider-earth",
            "--clock",
            "scaled:10",
            "--session",
            session,
            "--listen",
            ep,
            "--wait-for",
            "pilot,guidance,observer",
        )
        guidance = procs("guidance_node.node", "--session", session, "--connect", ep)
        procs("pilot_node.node", "--pilot", "autopilot", "--session", session, "--connect", ep)

        def sources(since):
            return {m.source for t, m in obs.of("pilot/control") if t >= since}

        deadline = time.monotonic() + 40
        while not obs.of("guidance/command") and time.monotonic() < deadline:
            time.sleep(0.05)
        assert obs.of("guidance/command"), "no guidance command"
        time.sleep(2.0)
        assert sources(time.monotonic() - 1.0) == {"autopilot"}

        t_kill = time.monotonic()
        guidance.p.send_signal(signal.SIGKILL)
        guidance.p.wait()
        time.sleep(5.0)
        assert "autopilot:holding" in sources(t_kill)
        n = len(obs.of("sim/state"))
        time.sleep(1.0)
        assert len(obs.of("sim/state")) - n > 300  # the sim goes on (500 states/s)
        events = [m.event for _, m in obs.of("sim/event")]
        assert "guidance_lost" in events

        procs("guidance_node.node", "--session", session, "--connect", ep)
        t_back = time.monotonic()
        deadline = t_back + 30
        while (
            not [1 for t, _ in obs.of("guidance/command") if t > t_back]
            and time.monotonic() < deadline
        ):
            time.sleep(0.05)
        time.sleep(1.0)
        assert sources(time.monotonic() - 0.5) == {"autopilot"}
        assert "guidance_joined" in [m.event for _, m in obs.of("sim/event")][len(events) :]
        obs.put("sim/command", M.make(M.SimCommand, action="stop", pilot_id="operator"))
        assert sim.wait(20) == 0, sim.err
    finally:
        obs.close()


def _intervals(obs, topic, since):
    """Gaps between the arrivals of `topic` at the observer after `since`."""
    t = np.array([t for t, _ in obs.of(topic) if t >= since])
    return np.diff(t)


def test_guidance_rates_in_real_time(procs, session_net):
    """In real time guidance answers at its default rates, REALTIME_COMMAND_RATE_HZ and
    REALTIME_FOOTPRINT_RATE_HZ, on the glider (the dearer footprint: ~30 ms a cycle on
    one quiet core). Medians of the gaps, so that a loaded machine's stalls do not
    decide; the band is ±40 % of the period: a schedule that adds each cycle's time to
    the period, or answers in bursts, falls out of it."""
    session, ep = session_net
    obs = Observer(session, ep)
    try:
        procs(
            "simnode.sim",
            "etkin-glider-earth",
            "--clock",
            "realtime",
            "--session",
            session,
            "--listen",
            ep,
            "--wait-for",
            "pilot,guidance,observer",
        )
        procs("guidance_node.node", "--session", session, "--connect", ep)
        procs("pilot_node.node", "--pilot", "autopilot", "--session", session, "--connect", ep)
        wait_for(lambda: obs.of("guidance/footprint"), 60, "a first guidance/footprint")
        t0 = time.monotonic() + 1.0  # past the first (cold) cycles
        time.sleep(7.0)
        for topic, hz in (
            ("guidance/command", M.REALTIME_COMMAND_RATE_HZ),
            ("guidance/footprint", M.REALTIME_FOOTPRINT_RATE_HZ),
        ):
            gaps = _intervals(obs, topic, t0)
            assert len(gaps) >= 10, f"{topic}: {len(gaps) + 1} messages in 6 s"
            med = float(np.median(gaps))
            assert 0.6 / hz < med < 1.4 / hz, f"{topic}: median gap {med:.3f} s at {hz:g} Hz"
    finally:
        obs.close()
