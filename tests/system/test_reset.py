"""A reset clears every node's memory: after `sim/command reset` a lockstep flight
with guidance and the autopilot is the fresh flight, message for message.

Two sessions of real processes side by side (`reentry run ... --clock lockstep
--pilot autopilot --mcap`): one reset by a test peer once the sim passes 300 s, one
fresh. In the first MCAP, what follows the reset (sim/state and
guidance/command from the step that goes back, pilot/control from the seq
that does) must equal the fresh MCAP's, field by field, all but compute_ms.
Guidance's density and L/D estimates, its warm starts, the autopilot's stored
commands and the pilot's sequence all start over; a command computed before
the reset is never flown after it.
"""

import json
import subprocess
import threading
from concurrent.futures import ThreadPoolExecutor

import msgspec

from contract import bus
from flightlog.reader import read_mcap
from tests.conftest import BIN
from tests.system.conftest import Observer, said_once

RESET_AT_S = 300.0
TOPICS = ("sim/state", "pilot/control", "guidance/command")


def _run(tmp_path, name, *extra):
    mcap = tmp_path / f"{name}.mcap"
    r = subprocess.run(
        [
            BIN,
            "run",
            "etkin-glider-earth",
            "--clock",
            "lockstep",
            "--rate-hz",
            "10",
            "--pilot",
            "autopilot",
            "--json",
            "--mcap",
            str(mcap),
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1]), str(mcap)


def _by_topic(path):
    out = {t: [] for t in TOPICS}
    for topic, _, msg in read_mcap(path, list(TOPICS), order="file"):
        out[topic].append(msgspec.to_builtins(msg))
    return {t: said_once(rows) for t, rows in out.items()}


def _after_last_drop(rows, key):
    """The rows from the last one whose `key` is not above its predecessor's."""
    start = 0
    for i in range(1, len(rows)):
        if rows[i][key] <= rows[i - 1][key] and not rows[i].get("paused"):
            start = i
    return rows[start:]


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "compute_ms"} for r in rows]


def test_after_a_reset_the_flight_is_the_fresh_flight(tmp_path):
    ep = bus.free_tcp_endpoint()
    obs = Observer("reset-test", [], listen=[ep])
    sent = threading.Event()

    def watch():
        while not sent.is_set():
            if any(m is not None and m.t_ns * 1e-9 >= RESET_AT_S for _, m in obs.of("sim/state")):
                obs.command("reset")
                sent.set()
            sent.wait(0.01)

    threading.Thread(target=watch, daemon=True).start()
    # the fresh flight is its own session, flown beside the other (a core each)
    with ThreadPoolExecutor(1) as ex:
        fresh = ex.submit(_run, tmp_path, "fresh")
        try:
            reset_summary, reset_mcap = _run(
                tmp_path, "reset", "--session", "reset-test", "--connect", ep,
                "--wait-for", "observer",
            )  # fmt: skip
        finally:
            sent.set()
            obs.close()
        fresh_summary, fresh_mcap = fresh.result()
    a, b = _by_topic(reset_mcap), _by_topic(fresh_mcap)
    states = _after_last_drop(a["sim/state"], "step")
    # the reset happened, past 300 s, and the path before it is in the log
    assert a["sim/state"][len(a["sim/state"]) - len(states) - 1]["t_ns"] >= RESET_AT_S * 1e9
    assert states[0]["step"] == 0
    assert states == b["sim/state"]
    assert _strip(_after_last_drop(a["guidance/command"], "step")) == _strip(b["guidance/command"])
    assert _after_last_drop(a["pilot/control"], "seq") == b["pilot/control"]
    for k in ("outcome", "miss_m", "landing_lat_deg", "landing_lon_deg", "peak_load_g"):
        assert reset_summary[k] == fresh_summary[k], k
