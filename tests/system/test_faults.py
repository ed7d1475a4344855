"""Node faults, on a real session of real processes over zenoh:
SIGKILL the pilot, the guidance and the recorder in turn mid-run, restart each;
freeze (SIGSTOP) a pilot and see it detected within its lease; kill the sim and
see the recorder close its file cleanly.

What is asserted, for each fault: the others carry on (states keep coming at
the clock's rate), the loss and the return are sim/event events (and in the
MCAP), the restarted node is back (token seen, and working: controls accepted,
commands published) within a second of joining, and every MCAP reads back.
"""

import os
import signal
import statistics
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader

from contract import bus
from contract import messages as M
from flightlog.reader import ReadReport, read_mcap
from tests.system.conftest import Observer, until, wait_for

LEASE_MS = 1000


def _event_after(obs, name, t_wall, detail=None):
    for t, m in obs.of("sim/event"):
        if t >= t_wall and m.event == name and (detail is None or detail in m.detail):
            return t
    return None


def _states_flow(obs, seconds=1.0, rate_hz=50 * 4):
    """States keep coming at (about) the clock's rate."""
    n0 = len(obs.of("sim/state"))
    time.sleep(seconds)
    n = len(obs.of("sim/state")) - n0
    assert n > 0.5 * rate_hz * seconds, f"{n} states in {seconds} s"


def _kill_and_restart(obs, proc, role, restart, timeout_s=30):
    """SIGKILL a node: its loss is an event within a second and the states keep
    coming; restart it: (the new process, wall time of its joining, spawn → join s)."""
    # the clock is read before the kill: the observer's thread may timestamp the loss
    # before this thread gets the GIL back from waitpid, and a later t_kill would miss it
    t_kill = time.monotonic()
    proc.kill()
    t_lost = wait_for(lambda: _event_after(obs, f"{role}_lost", t_kill), 2, f"{role}_lost")
    assert t_lost - t_kill < 1.0
    _states_flow(obs)
    t_spawn = time.monotonic()
    new = restart()
    t_back = wait_for(
        lambda: _event_after(obs, f"{role}_joined", t_kill), timeout_s, f"{role}_joined"
    )
    return new, t_back, t_back - t_spawn


MODULES = {
    "pilot": "pilot_node.node",
    "guidance": "guidance_node.node",
    "recorder": "flightlog.recorder",
}


def _import_s(module: str, n: int = 3) -> float:
    """Median time of `import module` in a fresh interpreter, under the load of now
    (timed inside it: the interpreter's own start and exit are left to the node)."""
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        for _ in range(n)
    ]
    return statistics.median(float(r.stdout) for r in runs)


def _rounded(d: dict) -> dict:
    return {k: round(v, 2) for k, v in d.items()}


def test_each_node_killed_and_restarted_the_others_carry_on(procs, tmp_path):
    session, ep = "faults", bus.free_tcp_endpoint()
    lease = ["--lease-ms", str(LEASE_MS)]
    obs = Observer(session, ep)
    net = lambda: ["--session", session, "--connect", ep, "--listen", bus.free_tcp_endpoint()]
    try:
        sim = procs(
            "simnode.sim",
            "etkin-glider-earth",
            "--clock",
            "scaled:4",
            "--listen",
            ep,
            "--session",
            session,
            "--wait-for",
            "pilot,recorder,guidance,observer",
            "--pilot-timeout-s",
            "0.5",
            *lease,
        )
        rec1 = procs("flightlog.recorder", *net(), "--mcap", str(tmp_path / "r1.mcap"), *lease)
        guid = procs("guidance_node.node", *net(), *lease)
        start_pilot = lambda: procs("pilot_node.node", "--pilot", "autopilot", *net(), *lease)
        pilot = start_pilot()
        wait_for(lambda: len(obs.of("guidance/command")) >= 2, 60, "guidance commands")

        # -- the pilot (the sim holds the last command meanwhile) --------------
        rejoin = {}
        t_pilot_kill = time.monotonic()
        pilot, t_back, rejoin["pilot"] = _kill_and_restart(obs, pilot, "pilot", start_pilot)
        # working again: its controls are accepted within a second of its return
        t_ctl = wait_for(
            lambda: next((t for t, m in obs.of("pilot/control") if t >= t_back), None),
            5,
            "a control from the new pilot",
        )
        assert t_ctl - t_back < 1.0
        # (its first control may come before its token: heard is looked for since the kill)
        wait_for(lambda: _event_after(obs, "pilot_heard", t_pilot_kill), 5, "pilot_heard")

        # -- the guidance (the autopilot holds its last command meanwhile) -----
        guid, t_back, rejoin["guidance"] = _kill_and_restart(
            obs, guid, "guidance", lambda: procs("guidance_node.node", *net(), *lease)
        )
        t_cmd = wait_for(
            lambda: next((t for t, m in obs.of("guidance/command") if t >= t_back), None),
            5,
            "a command from the new guidance",
        )
        assert t_cmd - t_back < 1.0
        # the autopilot flies guidance again (not "holding")
        wait_for(
            lambda: any(t > t_cmd and m.source == "autopilot" for t, m in obs.of("pilot/control")),
            5,
            "autopilot following",
        )

        # -- the recorder ------------------------------------------------------
        rec2, t_back, rejoin["recorder"] = _kill_and_restart(
            obs,
            rec1,
            "recorder",
            lambda: procs(
                "flightlog.recorder", *net(), "--mcap", str(tmp_path / "r2.mcap"), *lease
            ),
        )
        # process start to token: the interpreter and its imports, then the node's own
        # work (zenoh session, scenario query, build, subscriptions). The imports are
        # timed apart, under the same load (the sim at 4x, the recorder, this observer):
        # guidance's (numpy, numba) take 0.6-1.3 s on these 2-core machines, whatever the
        # node does, so the second is asserted on what the node adds to them
        imports = {r: _import_s(MODULES[r]) for r in rejoin}
        own = {r: rejoin[r] - imports[r] for r in rejoin}
        print("rejoin after restart (s):", _rounded(rejoin))
        print("  of which imports (s):   ", _rounded(imports))
        assert all(v < 1.0 for v in own.values()), (rejoin, imports)

        # -- a frozen pilot: seen gone within its lease ------------------------
        time.sleep(1.0)
        t_stop = time.monotonic()
        pilot.p.send_signal(signal.SIGSTOP)
        t_lost = wait_for(lambda: _event_after(obs, "pilot_lost", t_stop), 5, "frozen pilot lost")
        # lease 1 s; zenoh checks it on its keep-alive period (lease / 4): allow one more
        assert t_lost - t_stop < LEASE_MS / 1000 * 1.5, t_lost - t_stop
        _states_flow(obs)
        t_cont = time.monotonic()
        pilot.p.send_signal(signal.SIGCONT)
        wait_for(lambda: _event_after(obs, "pilot_joined", t_cont), 10, "thawed pilot rejoins")

        # -- the sim: the recorder closes its file cleanly ---------------------
        time.sleep(0.5)
        sim.kill()
        assert rec2.wait(20) == 0, rec2.err
        assert pilot.wait(10) == 0
        assert guid.wait(10) == 0
    finally:
        obs.close()

    # the killed recorder's file reads back up to what it wrote, and says what was lost
    rep = ReadReport(str(tmp_path / "r1.mcap"))
    states1 = [
        m for _, _, m in read_mcap(str(tmp_path / "r1.mcap"), "sim/state", report=rep, warn=False)
    ]
    assert len(states1) > 100
    events1 = [m.event for _, _, m in read_mcap(str(tmp_path / "r1.mcap"), "sim/event", warn=False)]
    assert {"pilot_lost", "pilot_joined", "guidance_lost", "guidance_joined"} <= set(events1)

    # the second recorder's file is complete (a footer and summary: closed cleanly), and it
    # holds the loss of the first recorder, from the sim's event history
    with open(tmp_path / "r2.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count > 0
    events2 = [(m.event, m.detail) for _, _, m in read_mcap(str(tmp_path / "r2.mcap"), "sim/event")]
    names2 = [e for e, _ in events2]
    assert "recorder_lost" in names2 and "recorder_joined" in names2
    assert names2.count("pilot_lost") >= 2  # killed, then frozen
    steps2 = [m.step for _, _, m in read_mcap(str(tmp_path / "r2.mcap"), "sim/state")]
    assert steps2 == list(range(steps2[0], steps2[0] + len(steps2)))  # none missing


def test_console_killed_the_session_flies_on_and_a_console_takes_over(tmp_path):
    """SIGKILL the console that flies a `reentry fly` session (in a real 80 × 24
    terminal): the sim, guidance and recorder carry on, control returns to the
    standby autopilot (events pilot_lost, control_returned), a console started
    afterwards rejoins at once (pilot_joined) and takes control with `t`
    (event authority); the MCAP holds all of it."""
    import json
    import shutil
    import uuid

    from tests.conftest import BIN
    from tests.system.test_fly_tmux import Tmux, _nodes_left

    if shutil.which("tmux") is None:
        pytest.skip("needs tmux")
    session = f"ckill-{uuid.uuid4().hex[:6]}"
    run_dir, out = tmp_path / "run", tmp_path / "out"
    env = f"REENTRY_RUNTIME_DIR={run_dir}"
    tm = Tmux(f"reentry-test-{session}")
    try:
        tm.fly(
            f"{env} {BIN} fly etkin-glider-earth --clock scaled:2 --session {session} "
            f"--out {out} --no-rrd; sleep 120"
        )
        doc = json.loads((run_dir / f"{session}.json").read_text())
        eps = [ep for r, e in doc["endpoints"].items() if r != "console" for ep in e]
        obs_peer = Observer(session, eps)
        time.sleep(1.0)
        fly_pid = int(doc["pid"])
        t_kill = time.monotonic()  # before the kill (see _kill_and_restart)
        os.kill(fly_pid, signal.SIGKILL)
        wait_for(
            lambda: _event_after(obs_peer, "control_returned", t_kill),
            5,
            "control back to the autopilot",
        )
        assert _event_after(obs_peer, "pilot_lost", t_kill) - t_kill < 1.0
        _states_flow(obs_peer, rate_hz=50 * 2)
        wait_for(
            lambda: any(
                t > t_kill and m.pilot_id == "autopilot" for t, m in obs_peer.of("pilot/control")
            ),
            10,
            "autopilot flying",
        )
        # a console comes back (the launcher is gone: connect by endpoints)
        con = " ".join(f"--connect {ep}" for ep in eps)
        t_start = time.monotonic()
        tm(
            "new-window",
            "-t",
            "fly",
            "-n",
            "back",
            f"{BIN} console --session {session} {con} --pilot-id console-2; sleep 60",
        )
        t_join = wait_for(
            lambda: _event_after(obs_peer, "pilot_joined", t_start, "console-2"),
            30,
            "the new console joins",
        )
        tm.wait_for("fly:back", lambda s: "ALT" in s and "cmd" in s)
        tm("send-keys", "-t", "fly:back", "t")
        wait_for(
            lambda: _event_after(obs_peer, "authority", t_join, "console-2"),
            10,
            "the new console takes control",
        )
        wait_for(
            lambda: any(
                m.pilot_id == "console-2" for t, m in obs_peer.of("pilot/control") if t > t_join
            ),
            10,
            "the new console flying",
        )
        obs_peer.put("sim/command", M.make(M.SimCommand, action="stop", pilot_id="operator"))
        assert until(lambda: _nodes_left(session) == [], 60, poll_s=0.2), _nodes_left(session)
        obs_peer.close()
    finally:
        tm("kill-server", check=False)
        for pid in _nodes_left(session):
            os.kill(int(pid), signal.SIGKILL)
    events = [
        (m.event, m.detail)
        for _, _, m in read_mcap(str(out / f"{session}.mcap"), "sim/event", warn=False)
    ]
    names = [e for e, _ in events]
    for e in ("pilot_lost", "control_returned", "pilot_joined", "authority"):
        assert e in names, (e, names)
    assert ("authority", "console-2") in events
