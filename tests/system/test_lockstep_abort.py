"""A lockstep session cannot hang: its pilot gone or silent ends it in one line, with
outcome `aborted` and exit 4; a pilot waiting on absent guidance holds before the sim
gives up on it (the pilot learns the sim's timeout from sim/scenario)."""

import json
import signal
import time

from contract import bus
from tests.system.conftest import Observer, wait_for


def _sim(procs, session, ep, *extra, scenario="etkin-glider-earth"):
    return procs(
        "simnode.sim",
        scenario,
        "--clock",
        "lockstep",
        "--rate-hz",
        "10",
        "--session",
        session,
        "--listen",
        ep,
        "--wait-for",
        "pilot,observer",
        "--json",
        *extra,
    )


def _pilot(procs, session, ep, *extra):
    return procs(
        "pilot_node.node",
        "--session",
        session,
        "--connect",
        ep,
        "--listen",
        bus.free_tcp_endpoint(),
        *extra,
    )


def _summary(p):
    return json.loads(p.out.strip().splitlines()[-1])


def test_the_pilot_killed_mid_flight_aborts_the_session_in_one_line(procs):
    session, ep = "abort-gone", bus.free_tcp_endpoint()
    obs = Observer(session, ep)
    try:
        sim = _sim(procs, session, ep)
        pilot = _pilot(procs, session, ep, "--pilot", "hold", "--lease-ms", "1000")
        wait_for(lambda: len(obs.of("sim/state")) > 500, 60, "states")
        t_kill = time.monotonic()
        pilot.kill()
        assert sim.wait(30) == 4
        took = time.monotonic() - t_kill
        # the lease (1 s) and the grace (1 s): well before the 10 s timeout
        assert took < 6.0, took
        lines = [ln for ln in sim.err.splitlines() if ln.strip()]
        assert len(lines) == 1 and "lockstep aborted at step" in lines[0]
        assert "pilot 'pilot-1' is gone" in lines[0]
        s = _summary(sim)
        assert s["outcome"] == "aborted" and s["abort"]["reason"] == "gone"
        assert s["abort"]["node"] == "pilot pilot-1" and s["abort"]["step"] > 500
        assert any(m.event == "aborted" for _, m in obs.of("sim/event"))
    finally:
        obs.close()


def test_a_silent_pilot_aborts_the_session_after_the_timeout(procs):
    session, ep = "abort-silent", bus.free_tcp_endpoint()
    obs = Observer(session, ep)
    try:
        sim = _sim(procs, session, ep, "--lockstep-timeout-s", "2")
        pilot = _pilot(procs, session, ep, "--pilot", "hold", "--lease-ms", "60000")
        wait_for(lambda: len(obs.of("sim/state")) > 200, 60, "states")
        pilot.p.send_signal(signal.SIGSTOP)  # frozen: its token stays for its lease
        try:
            assert sim.wait(30) == 4
        finally:
            pilot.p.send_signal(signal.SIGCONT)
        s = _summary(sim)
        assert s["outcome"] == "aborted" and s["abort"]["reason"] == "silent"
        assert "no control from pilot 'pilot-1' within 2 s" in sim.err
    finally:
        obs.close()


def test_an_autopilot_without_guidance_holds_before_a_short_sim_timeout(procs):
    """The sim waits 5 s; the autopilot, told so by sim/scenario, waits 2 s for the
    guidance that never comes, then 0.04 s a step: the flight lands, nothing aborts.
    Meanwhile the sim says the first state again (unanswered for a second): the pilot
    answers it again with the same control, which the sim takes as a repeat, so that
    every later control keeps its number (seq = step + 1) and nothing is refused."""
    session, ep = "abort-derived", bus.free_tcp_endpoint()
    obs = Observer(session, ep)
    try:
        sim = _sim(procs, session, ep, "--lockstep-timeout-s", "5", scenario="ballistic-plunge")
        pilot = _pilot(procs, session, ep, "--pilot", "autopilot", "--every-steps", "20")
        assert sim.wait(300) == 0, sim.err
        s = _summary(sim)
        assert s["outcome"] == "landed" and s["abort"] is None
        assert pilot.wait(30) == 0
        assert "autopilot: no guidance for step 0 within 2 s" in pilot.err
        controls = [m for _, m in obs.of("pilot/control") if m is not None]
        assert any(m.source == "autopilot:holding" for m in controls)
        states = [m for _, m in obs.of("sim/state") if m is not None]
        assert sum(st.step == 0 for st in states) >= 2, "the sim never said a state again"
        first = [m for m in controls if m.step == 0]
        assert len(first) >= 2 and all(m == first[0] for m in first), first
        assert all(m.seq == m.step + 1 for m in controls), "a control numbered out of step"
        assert all(st.control_seq in (-1, st.step) for st in states if st.step > 0)
        status = [m for _, m in obs.of("sim/status") if m is not None][-1]
        assert status.controls_rejected == 0, status
    finally:
        obs.close()
