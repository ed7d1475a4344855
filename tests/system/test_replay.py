"""Replay and re-simulation of real recorded sessions.

Two sessions are recorded once per module with `reentry run` (real sim,
pilot and recorder processes on zenoh):
- lockstep: etkin-glider-earth at 5 Hz flown to the end by a profile pilot;
- real time: the glider inside the atmosphere (tests/unit/test_resim.py's
  mid-entry scenario, from a TOML file) at 50 Hz for ~5 s with a profile pilot that
  changes α and σ every half second, paused and resumed and reset by an
  operator over the bus, then stopped with Ctrl-C.
Both must re-simulate bit for bit (tolerance 0: the states name the control
in effect, resim applies that message at that step). The bus replay is
watched by the test's own zenoh peer; the Rerun replay is compared with the
live .rrd.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from collections import Counter

import numpy as np
import pytest

from contract import bus
from contract import messages as M
from flightlog.reader import read_mcap
from tests.conftest import BIN, default_sigint
from tests.system.conftest import Observer, until
from tests.unit.test_resim import MID_ENTRY_TOML

pytestmark = pytest.mark.timeout(300)


def _run(*args, timeout=120):
    return subprocess.run(
        [BIN, *args], capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
    )


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    prof = d / "lockstep.csv"
    prof.write_text("t_s,alpha_deg,bank_deg,jettison\n0,63,0,0\n150,63,30,0\n400,45,-30,0\n")
    return d, prof


@pytest.fixture(scope="module")
def lockstep_log(logs):
    d, prof = logs
    mcap, rrd = d / "lockstep.mcap", d / "lockstep.rrd"
    r = _run(
        "run",
        "etkin-glider-earth",
        "--clock",
        "lockstep",
        "--rate-hz",
        "5",
        "--pilot",
        f"profile:{prof}",
        "--mcap",
        str(mcap),
        "--rrd",
        str(rrd),
        "--json",
        timeout=240,
    )
    assert r.returncode == 0, r.stderr
    return mcap, rrd


@pytest.fixture(scope="module")
def realtime_log(logs):
    """~5 s of real time with pause, resume and reset by an operator, then Ctrl-C."""
    d, _ = logs
    prof = d / "realtime.csv"
    rows = [f"{0.5 * i:g},{63 - 2 * (i % 5)},{(-1) ** i * 5 * i},0" for i in range(12)]
    prof.write_text("t_s,alpha_deg,bank_deg,jettison\n" + "\n".join(rows) + "\n")
    mcap = d / "realtime.mcap"
    scenario = d / "mid-entry.toml"  # inside the atmosphere: the inputs move it
    scenario.write_text(MID_ENTRY_TOML)
    session, ep = f"rt-{uuid.uuid4().hex[:8]}", bus.free_tcp_endpoint()
    p = subprocess.Popen(
        [
            BIN,
            "run",
            str(scenario),
            "--session",
            session,
            "--listen",
            ep,
            "--pilot",
            f"profile:{prof}",
            "--mcap",
            str(mcap),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # its group: killed whole on a failure
        preexec_fn=default_sigint,
    )
    obs = Observer(session, ep)
    command = obs.command

    def t_s():
        st = obs.of("sim/state")
        return st[-1][1].t_ns * 1e-9 if st else -1.0

    try:
        assert until(lambda: t_s() >= 1.2, 60), "the session did not start"
        command("pause")
        assert until(lambda: obs.of("sim/state")[-1][1].paused, 15.0)
        time.sleep(0.4)  # paused states, and controls applied while paused
        command("resume")
        assert until(lambda: t_s() >= 2.6, 15.0)
        command("reset")
        assert until(lambda: any(m.event == "reset" for _, m in obs.of("sim/event")), 15.0)
        assert until(lambda: 1.5 <= t_s() < 2.0, 15.0)
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=60)
    finally:
        obs.close()
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)  # the launcher and its nodes (they hold the pipes)
            p.communicate()
    assert p.returncode == 130
    return mcap


def test_lockstep_session_resims_bit_for_bit(lockstep_log):
    mcap, _ = lockstep_log
    r = _run("resim", str(mcap), "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    states = [m for _, _, m in read_mcap(str(mcap), "sim/state")]
    assert rep["steps_compared"] == len(states) == states[-1].step + 1 > 4000
    assert rep["exact"] and rep["identical_states"] == len(states)
    assert rep["max_position_deviation_m"] == 0.0 and rep["max_speed_deviation_mps"] == 0.0
    assert rep["inputs_applied"] == len(states) - 1  # one control answers each step
    assert rep["recorded_outcome"] == rep["resim_outcome"] == "landed"
    assert rep["clock"] == "lockstep" and rep["notes"] == []


def test_realtime_session_with_pause_and_reset_resims_bit_for_bit(realtime_log, tmp_path, capsys):
    r = _run("resim", str(realtime_log), "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    states = [m for _, _, m in read_mcap(str(realtime_log), "sim/state", order="file")]
    assert rep["clock"] == "realtime"
    assert rep["segments"] == 2 and rep["paused_states"] >= 10
    assert rep["states_compared"] == len(states) > 200
    # tolerance 0: the states name the control in effect, and resim applies it there
    assert rep["exact"], rep
    assert rep["max_position_deviation_m"] == 0.0 and rep["max_speed_deviation_mps"] == 0.0
    # the inputs mattered: the pilot changed α and σ every 0.5 s, in both flights
    assert rep["inputs_applied"] > 100 and rep["controls_missing"] == 0
    assert len({(s.alpha_cmd_deg, s.bank_cmd_deg) for s in states}) >= 6
    assert rep["gaps"] == 0

    # the recorder killed mid-run: a truncated copy re-simulates what was written, and says
    # what was lost
    cut = tmp_path / "cut.mcap"
    data = realtime_log.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    r = _run("resim", str(cut), "--json")
    assert r.returncode == 0, r.stderr
    rc = json.loads(r.stdout)
    assert rc["exact"] and not rc["complete"] and 0 < rc["states_compared"] < len(states)
    assert any("no footer" in n and "recovered" in n for n in rc["notes"]), rc["notes"]

    # the same, in-process through the CLI's main (a process each costs ~1 s of start-up)
    from reentry.cli import main

    assert main(["log", "info", str(cut)]) == 0
    out = capsys.readouterr().out
    assert "INCOMPLETE" in out and "note:" in out and "no footer" in out

    # a corrupted or foreign file: one clear line, no traceback
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all" * 100)
    broken = tmp_path / "broken.mcap"  # footer intact, a chunk damaged
    broken.write_bytes(data[:2000] + bytes(b ^ 0x5A for b in data[2000:6000]) + data[6000:])
    for cmd in (
        ("resim", str(bad)),
        ("replay", str(bad), "--rrd", str(tmp_path / "x.rrd")),
        ("log", "info", str(bad)),
        ("resim", str(tmp_path / "missing.mcap")),
        ("replay", str(broken), "--bus", "--speed", "max"),
    ):
        code = main(list(cmd))
        err = capsys.readouterr().err
        assert code == 2, (cmd, err)
        assert len(err.strip().splitlines()) == 1 and err.startswith("reentry "), err
    assert main(["resim", str(broken), "--json"]) in (0, 1, 2)
    err = capsys.readouterr().err
    assert "Traceback" not in err


def test_replay_into_rerun_has_the_live_entities(lockstep_log, tmp_path):
    from rerun.chunk import RrdReader

    mcap, live = lockstep_log
    out = tmp_path / "replayed.rrd"
    r = _run("replay", str(mcap), "--rrd", str(out))
    assert r.returncode == 0, r.stderr

    def entities(path):
        rows, static = Counter(), set()
        for c in RrdReader(str(path)).stream().to_chunks():
            if c.is_static:
                static.add(c.entity_path)
            else:
                rows[c.entity_path] += c.num_rows
        return rows, static

    (rows_live, static_live), (rows_rep, static_rep) = entities(live), entities(out)
    assert static_rep == static_live and {"/world/planet", "/world/destination"} <= static_rep
    assert rows_rep == rows_live  # same entities, same number of rows
    assert rows_rep["/plots/altitude_km"] > 4000 and rows_rep["/world/trajectory"] > 100
    assert RrdReader(str(out)).blueprints()


def test_log_info_and_export(lockstep_log, tmp_path, capsys):
    mcap, _ = lockstep_log
    r = _run("log", "info", str(mcap), "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    n_states = sum(1 for _ in read_mcap(str(mcap), "sim/state"))
    assert (
        info["topics"]["sim/state"] == n_states and info["topics"]["pilot/control"] == n_states - 1
    )
    assert info["outcome"] == "end_of_entry" and info["clock"] == "lockstep"
    assert info["scenario"]["name"] == "etkin-glider-earth" and info["scenario"]["rate_hz"] == 5
    assert abs(info["sim_time_s"] - 0.2 * (n_states - 1)) < 0.2 and info["complete"]
    csv_path, pq_path = tmp_path / "s.csv", tmp_path / "s.parquet"
    from reentry.cli import main  # in-process: a process costs ~1 s

    assert main(["log", "export", str(mcap), "--topic", "sim/state", "--csv", str(csv_path)]) == 0
    assert (
        main(["log", "export", str(mcap), "--topic", "sim/state", "--parquet", str(pq_path)]) == 0
    )
    import csv

    import pyarrow.parquet as pq

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    table = pq.read_table(pq_path)
    assert len(rows) == table.num_rows == n_states
    assert float(rows[-1]["alt_m"]) == table.column("alt_m")[-1].as_py()
    assert [int(r["step"]) for r in rows] == list(range(n_states))
    assert main(["log", "export", str(mcap), "--topic", "no/such", "--csv", str(csv_path)]) == 2
    assert "expected one of" in capsys.readouterr().err


@contextlib.contextmanager
def _replaying(mcap, session, ep, *extra):
    """A `reentry replay --bus` process and an observer of its session; afterwards the
    observer is closed and the process killed if it still runs."""
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "flightlog.replay",
            str(mcap),
            "--bus",
            "--session",
            session,
            "--listen",
            ep,
            "--wait-for",
            "observer",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
    )
    obs = Observer(session, ep)
    try:
        yield p, obs
    finally:
        obs.close()
        if p.poll() is None:
            p.kill()


def _to_the_end(p):
    """The replayer's (stdout, stderr) once it has ended, and what it sent last arrived."""
    out, err = p.communicate(timeout=60)
    time.sleep(0.3)
    return out, err


def test_bus_replay_every_message_in_order_at_the_scaled_timing(realtime_log):
    recorded = [
        (t, m) for t, _, m in read_mcap(str(realtime_log), order="file") if t != "sim/scenario"
    ]
    # the expected clock: sim time of the states, a reset costing nothing, pauses skipped
    expect, pos, prev = [], 0.0, None
    for t, m in recorded:
        if t == "sim/state":
            if prev is not None and m.t_ns > prev:
                pos += (m.t_ns - prev) * 1e-9
            prev = m.t_ns
            expect.append(pos)
    speed = 2.0
    span = expect[-1] / speed
    assert span > 1.5
    session, ep = f"rp-{uuid.uuid4().hex[:8]}", bus.free_tcp_endpoint()
    with _replaying(realtime_log, session, ep, "--speed", str(speed)) as (p, obs):
        # the scenario answers as a live sim's would
        assert until(
            lambda: any(
                r.ok is not None
                for r in obs.z.get(M.TOPICS["sim/scenario"].key(session), timeout=1.0)
            ),
            20,
        )
        out, err = _to_the_end(p)
    assert p.returncode == 0, err
    assert f"listening on {ep}" in out and f"--session {session}" in out
    got = [(t, m) for _, t, m in obs.msgs]
    assert len(got) == len(recorded)
    assert got == recorded  # every message, decoded equal, in order
    rx = np.array([t for t, topic, _ in obs.msgs if topic == "sim/state"])
    due = np.array(expect) / speed
    # the scaled timing, ±10 % (zenoh latency is < 1 ms; the tolerance is for a loaded
    # 2-core machine). The clock is the fitted slope of arrival against due time, and the
    # arrivals are measured from the median offset, not from the first arrival, which
    # one late delivery would shift for all the others.
    rate = np.polyfit(due, rx, 1)[0]
    assert abs(rate - 1.0) <= 0.1, rate
    worst = float(np.max(np.abs(rx - np.median(rx - due) - due)))
    assert worst <= 0.1 * span, (worst, span)


def test_bus_replay_pauses_and_resumes_on_sim_command(realtime_log):
    n_total = sum(1 for t, _, _ in read_mcap(str(realtime_log)) if t == "sim/state")
    session, ep = f"rp-{uuid.uuid4().hex[:8]}", bus.free_tcp_endpoint()
    with _replaying(realtime_log, session, ep, "--speed", "3") as (p, obs):

        def command(action, seq):
            obs.put("sim/command", M.make(M.SimCommand, action=action, pilot_id="console", seq=seq))

        assert until(lambda: len(obs.of("sim/state")) >= 20, 30)
        command("pause", 1)
        time.sleep(0.3)  # what was in flight arrives
        n = len(obs.of("sim/state"))
        time.sleep(1.0)
        assert len(obs.of("sim/state")) == n < n_total  # nothing while paused
        command("step", 2)
        assert until(lambda: len(obs.of("sim/state")) == n + 1, 5)
        time.sleep(0.5)
        assert len(obs.of("sim/state")) == n + 1  # one state on, then paused again
        command("resume", 3)
        out, err = _to_the_end(p)
    assert p.returncode == 0, err
    assert "paused at" in out and "resumed at" in out
    assert len(obs.of("sim/state")) == n_total
