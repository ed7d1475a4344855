"""Hostile input: 10,000 hostile messages to every topic of a lockstep
session with guidance, autopilot and recorder, all real processes on zenoh.

No node crashes or stalls; every hostile message is refused and counted where
it arrived (sim/status for the sim, node/status for the others, the recorder's
`<topic>/rejected` channels); and the fuzzed flight is the clean flight, state
for state, byte for byte (the run is lockstep: deterministic).
"""

import json
import subprocess
import sys
import time
from collections import Counter

from contract import bus
from contract import messages as M
from flightlog.reader import read_mcap
from tests.conftest import BIN
from tests.system.conftest import said_once

PER_TOPIC = 10_000


def _run(tmp_path, name, session, endpoint, wait_for_fuzz):
    cmd = [
        BIN,
        "run",
        "etkin-glider-earth",
        "--clock",
        "lockstep",
        "--rate-hz",
        "10",
        "--pilot",
        "autopilot",
        "--mcap",
        str(tmp_path / f"{name}.mcap"),
        "--json",
        "--session",
        session,
        "--listen",
        endpoint,
    ]
    if wait_for_fuzz:
        cmd += ["--wait-for", "fuzz"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _states(path):
    return said_once([(m.step, M.encode(m)) for _, _, m in read_mcap(str(path), "sim/state")])


def test_lockstep_flight_under_fuzz_is_the_clean_flight(tmp_path):
    # the clean flight is its own session, flown beside the fuzzed one
    clean = _run(tmp_path, "clean", "fz-clean", bus.free_tcp_endpoint(), False)
    session, ep = "fz-hostile", bus.free_tcp_endpoint()
    run = _run(tmp_path, "fuzzed", session, ep, True)
    # a console watching the session (its bus half: what the display reads)
    from pilot_console.link import ConsoleLink

    console = ConsoleLink(session, observer=True, connect=[ep])
    t0 = time.monotonic()
    fz = subprocess.run(
        [
            sys.executable,
            "-m",
            "reentry.fuzz",
            "--session",
            session,
            "--connect",
            ep,
            "--count",
            str(PER_TOPIC),
            "--wait-s",
            "0.5",
            "--wait-for",
            "sim,pilot,guidance,recorder,observer",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    fuzz_s = time.monotonic() - t0
    assert fz.returncode == 0, fz.stderr
    sent = json.loads(fz.stdout.strip().splitlines()[-1])
    out2, err2 = run.communicate(timeout=300)
    run_s = time.monotonic() - t0
    _, err = clean.communicate(timeout=300)
    assert clean.returncode == 0, err
    time.sleep(0.5)
    console_health, console_state = console.health.status(), console.state
    console.close()
    assert run.returncode == 0, err2
    assert "Traceback" not in err2, err2
    summary = json.loads(out2.strip().splitlines()[-1])
    assert summary["nodes_failed"] == {}
    # the fuzz ran while the flight did (else the comparison below proves nothing)
    assert fuzz_s < run_s, (fuzz_s, run_s)

    # 1. the fuzzed trajectory is the clean one, every state byte for byte
    a, b = _states(tmp_path / "clean.mcap"), _states(tmp_path / "fuzzed.mcap")
    assert len(a) == len(b) and len(a) > 5000
    assert a == b

    # 2. the sim refused and counted every hostile pilot/control and sim/command
    status = summary["status"]
    n_intruder = PER_TOPIC // 10
    assert status["controls_rejected"] == PER_TOPIC + n_intruder, status["rejected_by_reason"]
    assert status["rejected_by_reason"]["no_authority"] == n_intruder
    cmd_rej = sum(n for k, n in status["rejected_by_reason"].items() if k.startswith("sim/command"))
    assert cmd_rej == PER_TOPIC + n_intruder
    assert status["controls_accepted"] == len(a) - 1  # one per step, nothing else

    # 3. guidance and pilot refused and counted every hostile sim/state (and the
    # autopilot every hostile guidance/command); their last node/status says so
    last = {}
    for _, _, st in read_mcap(str(tmp_path / "fuzzed.mcap"), "node/status"):
        last[st.role] = st
    assert {"guidance", "pilot"} <= set(last)
    by_topic = lambda st, topic: sum(
        n for k, n in st.rejected_by_reason.items() if k.split()[0] == topic
    )
    assert by_topic(last["guidance"], "sim/state") == PER_TOPIC
    assert by_topic(last["pilot"], "sim/state") == PER_TOPIC
    assert by_topic(last["pilot"], "guidance/command") == PER_TOPIC

    # the console counted every hostile message of the five topics it reads, and
    # followed the flight to its end
    for topic in ("sim/state", "sim/event", "sim/status", "guidance/footprint", "guidance/command"):
        assert by_topic(console_health, topic) == PER_TOPIC, topic
    assert console_state.phase == "ended" and console_state.step == len(a) - 1

    # 4. the recorder kept each refused payload in <topic>/rejected, and the
    # well-formed intruder controls as what they were (the sim refused them)
    rejected = Counter(
        t
        for t, _, _ in read_mcap(str(tmp_path / "fuzzed.mcap"), [f"{t}/rejected" for t in M.TOPICS])
    )
    for t in M.TOPICS:
        assert rejected[f"{t}/rejected"] == PER_TOPIC, t
    intruders = [
        m
        for _, _, m in read_mcap(str(tmp_path / "fuzzed.mcap"), "pilot/control")
        if m.pilot_id == "intruder"
    ]
    assert len(intruders) == n_intruder
    # nothing of the other session reached anyone
    assert sent["by_class"]["other_session"] == n_intruder
    assert not [
        m
        for _, _, m in read_mcap(str(tmp_path / "fuzzed.mcap"), "pilot/control")
        if m.seq >= 10**9 and m.pilot_id == "pilot-1"
    ]
