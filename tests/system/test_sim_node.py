"""The sim node over zenoh, with real processes: lockstep equals `reentry
trajectory`, real-time rate, a pilot killed mid-run."""

import json
import signal
import time

import numpy as np

from contract import messages as M
from simnode.profile import Profile
from simnode.scenario import load
from simnode.sim.trajectory import fly
from tests.system.conftest import Observer

PROFILE = "t_s,alpha_deg,bank_deg\n0,63,0\n120,63,35\n300.05,50,-35\n"
STATE_FIELDS = [
    f
    for f in M.SimState.__struct_fields__
    if f not in ("schema_version", "t_ns", "paused", "control_seq", "control_pilot_id")
]


def test_lockstep_run_equals_the_trajectory_command(tmp_path, procs, session_net):
    """Lockstep sim + profile pilot as processes: every published state equals
    the one `reentry trajectory --profile` computes for that tick, bit for bit
    (same Simulation.tick, same command sampling)."""
    session, ep = session_net
    prof = tmp_path / "p.csv"
    prof.write_text(PROFILE)
    obs = Observer(session, ep)
    try:
        sim = procs(
            "simnode.sim",
            "etkin-glider-earth",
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
        )
        pilot = procs(
            "pilot_node.node", "--pilot", f"profile:{prof}", "--session", session, "--connect", ep
        )
        assert sim.wait(120) == 0, sim.err
        assert pilot.wait(20) == 0, pilot.err
        time.sleep(0.3)
        states = [m for _, m in obs.of("sim/state")]
    finally:
        obs.close()
    sc = load("etkin-glider-earth").with_rate(10)
    summary, rows = fly(sc, profile=Profile.load(prof), record=True)
    assert len(states) == len(rows) == summary["steps"] // 10 + 2 - (summary["steps"] % 10 == 0)
    for st, row in zip(states, rows):
        assert st.step == row["step"] and st.t_ns == round(row["t_s"] * 1e9)
        for f in STATE_FIELDS:
            assert getattr(st, f) == row[f], (st.step, f)
    s = json.loads(sim.out.strip().splitlines()[-1])
    assert s["landing_lon_deg"] == summary["landing_lon_deg"]
    assert s["status"]["controls_rejected"] == 0


def test_realtime_50hz_for_5s(procs, session_net):
    """Real time at 50 Hz: 250 ± 2 states in 5 s of wall time, overruns counted
    in sim/status; stopped through the bus."""
    session, ep = session_net
    obs = Observer(session, ep)
    try:
        sim = procs(
            "simnode.sim",
            "etkin-glider-earth",
            "--clock",
            "realtime",
            "--session",
            session,
            "--listen",
            ep,
            "--wait-for",
            "pilot,observer",
            "--json",
        )
        procs("pilot_node.node", "--pilot", "hold", "--session", session, "--connect", ep)
        deadline = time.monotonic() + 30
        while not obs.of("sim/state") and time.monotonic() < deadline:
            time.sleep(0.01)
        t0 = obs.of("sim/state")[0][0]
        time.sleep(6.5)
        obs.put("sim/command", M.make(M.SimCommand, action="stop", pilot_id="operator"))
        assert sim.wait(20) == 0, sim.err
        states = obs.of("sim/state")
        status = [m for _, m in obs.of("sim/status")]
    finally:
        obs.close()
    # The rate is the slope of arrival time against step, fitted over 5 s of
    # wall time: one late first delivery (a route still being set up, a busy
    # core) must not skew it as anchoring a 5 s window on that one state did
    # (CI once counted 256: the sim caught up on its absolute deadlines after
    # a delivery stalled, which is the clock's design, not a rate error).
    in5 = [(t, m.step) for t, m in states if t0 + 0.5 <= t < t0 + 5.5]
    t_s = np.array([t for t, _ in in5])
    step = np.array([k for _, k in in5], dtype=float)
    period_s = np.polyfit(step, t_s, 1)[0]
    assert abs(5.0 / period_s - 250) <= 2, period_s  # 250 ± 2 states in 5 s
    # and arrivals stay on the fitted schedule, without drift
    resid_ms = (t_s - np.polyval(np.polyfit(step, t_s, 1), step)) * 1e3
    assert np.percentile(np.abs(resid_ms), 90) < 20.0
    steps = [m.step for _, m in states]
    assert steps == list(range(steps[0], steps[0] + len(steps)))  # none missing
    assert status and all(s.overruns >= 0 and s.clock == "realtime" for s in status)
    # jitter: each status says p50/p99 of its own second (50 ticks). The clock's own
    # accuracy is sub-ms (stack-notes: p99 0.44-0.7 ms); a shared machine can still stall
    # the process once for tens of ms (CI: one second with p99 27 ms and an overrun), which
    # the clock counts and catches up on its deadlines (the rate check above). So: every
    # second's p50 under 2 ms, and at most one second of the six with p99 over a tick.
    windows = [s for s in status if s.step > 0]
    assert len(windows) >= 5
    assert max(s.jitter_p50_ms for s in windows) < 2.0
    late = [round(s.jitter_p99_ms, 1) for s in windows if s.jitter_p99_ms >= 20.0]
    assert len(late) <= 1, late
    assert status[-1].controls_accepted > 0


def test_killed_pilot_leaves_the_sim_running(procs, session_net):
    """SIGKILL the pilot: the sim goes on (states keep coming), says the pilot
    is lost and that it holds the last command."""
    session, ep = session_net
    obs = Observer(session, ep)
    try:
        sim = procs(
            "simnode.sim",
            "etkin-glider-earth",
            "--clock",
            "realtime",
            "--session",
            session,
            "--listen",
            ep,
            "--wait-for",
            "pilot,observer",
            "--pilot-timeout-s",
            "0.5",
        )
        pilot = procs("pilot_node.node", "--pilot", "hold", "--session", session, "--connect", ep)
        deadline = time.monotonic() + 30
        while len(obs.of("sim/state")) < 50 and time.monotonic() < deadline:
            time.sleep(0.01)
        pilot.p.send_signal(signal.SIGKILL)
        pilot.p.wait()
        n_at_kill = len(obs.of("sim/state"))
        time.sleep(2.0)
        n_after = len(obs.of("sim/state"))
        events = [m.event for _, m in obs.of("sim/event")]
        obs.put("sim/command", M.make(M.SimCommand, action="stop", pilot_id="operator"))
        assert sim.wait(20) == 0, sim.err
    finally:
        obs.close()
    assert n_after - n_at_kill >= 90  # ~100 states in 2 s at 50 Hz
    assert "pilot_joined" in events and "pilot_lost" in events
    assert "pilot_silent" in events and "control_held" in events
