"""`reentry run`: sim, recorder and pilot as processes; the flight read back
from the MCAP with the mcap reader, the .rrd with the Rerun SDK."""

import json
import os
import signal
import subprocess
import time
from collections import Counter

import jsonschema
import pytest
from mcap.reader import make_reader

from contract import messages as M
from flightlog.reader import read_mcap
from simnode.profile import Profile
from simnode.scenario import load
from simnode.sim.trajectory import fly
from tests.conftest import BIN, default_sigint

STATE_FIELDS = [
    f
    for f in M.SimState.__struct_fields__
    if f not in ("schema_version", "t_ns", "paused", "control_seq", "control_pilot_id")
]


def test_lockstep_run_logged_to_mcap_equals_the_trajectory(tmp_path):
    prof = tmp_path / "p.csv"
    prof.write_text("t_s,alpha_deg,bank_deg,jettison\n0,63,0,0\n150,63,30,0\n400,45,-30,0\n")
    mcap, rrd = tmp_path / "f.mcap", tmp_path / "f.rrd"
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
            f"profile:{prof}",
            "--mcap",
            str(mcap),
            "--rrd",
            str(rrd),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    ref, rows = fly(
        load("etkin-glider-earth").with_rate(10), profile=Profile.load(prof), record=True
    )
    for k in (
        "outcome",
        "peak_load_g",
        "landing_lat_deg",
        "landing_lon_deg",
        "miss_m",
        "time_of_flight_s",
        "heat_load_jpm2",
    ):
        assert summary[k] == ref[k], k
    assert summary["nodes_failed"] == {}

    # the trajectory, read back from the MCAP, equals the trajectory command's
    states = [m for t, _, m in read_mcap(str(mcap), "sim/state")]
    assert len(states) == len(rows)
    for st, row in zip(states, rows):
        for f in STATE_FIELDS:
            assert getattr(st, f) == row[f], (st.step, f)

    # every message validates against its channel's schema; log_time = epoch + t_ns
    counts = Counter()
    with open(mcap, "rb") as f:
        reader = make_reader(f)
        epoch = None
        validators = {}
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            if schema is None or schema.encoding != "jsonschema":
                continue
            js = json.loads(schema.data)
            v = validators.setdefault(
                channel.id, jsonschema.validators.validator_for(js, default=None)(js)
            )
            doc = json.loads(message.data)
            v.validate(doc)
            if channel.topic == "sim/scenario":
                epoch = doc["epoch_ns"]
            if channel.topic == "sim/state":
                assert message.log_time == epoch + doc["t_ns"]
    assert counts["sim/state"] == len(rows)
    assert counts["pilot/control"] == len(rows) - 1  # one answer per state but the last
    assert counts["foxglove/vehicle"] > 100 and counts["foxglove/events"] >= 3

    # the .rrd holds the views' entities
    from rerun.chunk import RrdReader

    paths = {c.entity_path for c in RrdReader(str(rrd)).stream().to_chunks()}
    assert {
        "/world/vehicle",
        "/world/trajectory",
        "/plots/altitude_km",
        "/plots/load_g",
        "/plots/bank_deg",
        "/events",
    } <= paths


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_stops_every_node(tmp_path, sig):
    """SIGINT to `reentry run` (real time), or SIGTERM as a supervisor sends it: it stops
    all its nodes, leaves a readable MCAP, and returns 130."""
    mcap = tmp_path / "f.mcap"
    session = f"sig{int(sig)}-{os.getpid()}"
    p = subprocess.Popen(
        [BIN, "run", "lunar-return-capsule", "--session", session, "--mcap", str(mcap)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=default_sigint,
    )
    try:
        # mid-flight: states are in the log (not a fixed sleep: a cold numba cache takes
        # seconds to compile before the first tick)
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not (
            mcap.exists() and len(list(read_mcap(str(mcap), "sim/state", warn=False))) > 100
        ):
            time.sleep(0.5)
        p.send_signal(sig)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130
    left = subprocess.run(["pgrep", "-f", session], capture_output=True, text=True).stdout.split()
    assert left == []
    states = [m for _, _, m in read_mcap(str(mcap), "sim/state")]
    assert len(states) > 50 and states[-1].phase != "ended"
