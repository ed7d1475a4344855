"""The flight recorder as a real process on a real zenoh link.

The test process plays the sim: it serves the `sim/scenario` queryable and
publishes real states of `etkin-glider-earth` (simnode.sim.simulation.Simulation), events,
pilot controls and loop status; the recorder (`python -m
flightlog.recorder`) listens on a free loopback endpoint.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from collections import Counter, defaultdict
from contextlib import contextmanager

import jsonschema
import pytest
import zenoh
from mcap.reader import make_reader

from contract import bus
from contract import messages as m
from flightlog.foxglove import wrap_lon
from flightlog.reader import ReadReport, read_mcap, read_metadata
from simnode.scenario import load
from simnode.sim.simulation import Simulation

pytestmark = pytest.mark.timeout(120)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIO = "etkin-glider-earth"
OUR_TOPICS = ("sim/state", "sim/event", "sim/status", "pilot/control", "sim/command")


# -- the sim side --------------------------------------------------------------------
def flight(every: int = 100):
    """A whole real entry: every `every`-th state, every event, as (topic, message)."""
    sc = load(SCENARIO)
    sim = Simulation(sc)
    out = [("sim/state", sim.state_message())]
    while not sim.done:
        for e in sim.tick():
            out.append(
                (
                    "sim/event",
                    m.make(
                        m.SimEvent,
                        step=sim.tick_index,
                        t_ns=round(e["t_s"] * 1e9),
                        event=e["event"],
                        value=e["value"],
                    ),
                )
            )
        if sim.tick_index % every == 0 or sim.done:
            out.append(("sim/state", sim.state_message()))
    return sc, sim, out


def status_msg(st: m.SimState) -> m.SimStatus:
    return m.make(
        m.SimStatus,
        step=st.step,
        t_ns=st.t_ns,
        clock="realtime",
        rate_hz=50.0,
        paused=False,
        overruns=0,
        jitter_p50_ms=0.1,
        jitter_p99_ms=0.5,
        jitter_max_ms=1.2,
        real_time_factor=1.0,
        controls_accepted=st.step,
        controls_rejected=0,
        controls_clamped=0,
        rejected_by_reason={"stale": 0},
        pilot_id="test-pilot",
        pilots=["test-pilot"],
        pilot_silent=False,
    )


@contextmanager
def zenoh_session(ep: str):
    z = bus.open_session(connect=[ep])
    try:
        yield z
    finally:
        z.close()


@contextmanager
def recorder(tmp_path, sid: str, ep: str, *extra: str):
    """The recorder as a subprocess; killed in the end whatever happened."""
    out = open(tmp_path / "recorder.out", "w")
    err = open(tmp_path / "recorder.err", "w")
    cmd = [
        sys.executable,
        "-m",
        "flightlog.recorder",
        "--session",
        sid,
        "--listen",
        ep,
        "--id",
        "t",
        *extra,
    ]
    p = subprocess.Popen(cmd, cwd=REPO, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
    try:
        yield p
    finally:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)
        out.close()
        err.close()


def logs(tmp_path) -> str:
    return (
        (tmp_path / "recorder.out").read_text()
        + "\n--- stderr ---\n"
        + (tmp_path / "recorder.err").read_text()
    )


def wait_for_token(z: zenoh.Session, key: str, proc, tmp_path, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"recorder exited early ({proc.returncode}):\n{logs(tmp_path)}"
        if any(r.ok is not None for r in z.liveliness().get(key, timeout=0.5)):
            return
        time.sleep(0.05)
    pytest.fail(f"no liveliness token {key} after {timeout_s} s:\n{logs(tmp_path)}")


def publishers(z: zenoh.Session, sid: str) -> dict:
    return {
        name: z.declare_publisher(
            t.key(sid),
            congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
        )
        for name, t in m.TOPICS.items()
        if name != "sim/scenario"
    }


def serve_scenario(z: zenoh.Session, sid: str, info: m.ScenarioInfo):
    payload = m.encode(info)
    return z.declare_queryable(
        m.TOPICS["sim/scenario"].key(sid), lambda q: q.reply(q.key_expr, payload)
    )


def new_session_id() -> str:
    return f"flt{uuid.uuid4().hex[:10]}"


def wait_exit(proc, tmp_path, timeout_s: float) -> int:
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        pytest.fail(f"recorder did not stop by itself within {timeout_s} s:\n{logs(tmp_path)}")


# -- the tests ---------------------------------------------------------------------------
def test_recorder_writes_every_message_and_stops_after_the_entry(tmp_path):
    t_start = time.time_ns()
    sc, sim, seq = flight()
    n_states = sum(1 for t, _ in seq if t == "sim/state")
    assert 300 < n_states < 600 and any(
        e.event == "end_of_entry" for t, e in seq if t == "sim/event"
    )
    epoch = time.time_ns() - 5_000_000_000
    info = sc.info(epoch)
    sid, ep = new_session_id(), bus.free_tcp_endpoint()
    mcap_path, rrd_path = str(tmp_path / "flight.mcap"), str(tmp_path / "flight.rrd")
    garbage = b'{"schema_version": 1, "step": "not a number"'
    sent = defaultdict(list)  # topic → [(payload, expected t_ns)]
    t_run = time.monotonic()
    with (
        recorder(tmp_path, sid, ep, "--mcap", mcap_path, "--rrd", rrd_path) as proc,
        zenoh_session(ep) as z,
    ):
        sim_token = z.liveliness().declare_token(m.alive_key(sid, "sim", "test"))
        wait_for_token(z, m.alive_key(sid, "recorder", "t"), proc, tmp_path)
        pubs = publishers(z, sid)
        queryable = None
        last_state_t = garbage_t = 0
        k = 0
        for i, (topic, msg) in enumerate(seq):
            if i == 50:  # the first 50 wait in the recorder for the scenario's answer
                queryable = serve_scenario(z, sid, info)
            payload = m.encode(msg)
            pubs[topic].put(payload)
            sent[topic].append((payload, msg.t_ns))
            if topic != "sim/state":
                continue
            last_state_t = msg.t_ns
            k += 1
            if k % 4 == 0:
                pc = m.make(
                    m.PilotControl,
                    pilot_id="test-pilot",
                    seq=k,
                    step=msg.step,
                    alpha_deg=63.0,
                    bank_deg=float(k % 30),
                )
                pubs["pilot/control"].put(m.encode(pc))
                sent["pilot/control"].append((m.encode(pc), last_state_t))
            if k % 100 == 0:
                st = status_msg(msg)
                pubs["sim/status"].put(m.encode(st))
                sent["sim/status"].append((m.encode(st), st.t_ns))
            if k == 120:
                pubs["sim/state"].put(garbage)  # refused, kept raw
                garbage_t = last_state_t
                cmd = m.make(m.SimCommand, action="pause", pilot_id="test-pilot", seq=1)
                pubs["sim/command"].put(m.encode(cmd))
                sent["sim/command"].append((m.encode(cmd), last_state_t))
        rc = wait_exit(proc, tmp_path, 30)
        run_s = time.monotonic() - t_run
        t_end = time.time_ns()
        del queryable, sim_token
    out = logs(tmp_path)
    assert rc == 0, out
    assert "stopped: sim/event end_of_entry" in out
    assert "rejected 1" in out
    assert run_s < 15, f"recorder took {run_s:.1f} s"

    # -- the MCAP, with the standard reader ----------------------------------------------
    with open(mcap_path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        assert summary is not None, "no summary: the file was not closed"
        got = defaultdict(list)
        for schema, channel, message in r.iter_messages(log_time_order=False):
            got[channel.topic].append((schema, channel, message))
        meta = {md.name: dict(md.metadata) for md in r.iter_metadata()}

    # zero loss, payloads as sent, in order; log_time = epoch + t_ns (or the last state's)
    for topic in OUR_TOPICS:
        recs = got[topic]
        assert [msg.data for _, _, msg in recs] == [p for p, _ in sent[topic]], topic
        assert [msg.log_time for _, _, msg in recs] == [epoch + t for _, t in sent[topic]], topic
        assert all(t_start <= msg.publish_time <= t_end for _, _, msg in recs), topic
        schema, channel = recs[0][0], recs[0][1]
        assert schema.name == m.TOPICS[topic].type.__name__ and schema.encoding == "jsonschema"
        assert channel.message_encoding == "json"
        assert json.loads(schema.data) == m.schema_of(topic)
        assert summary.statistics.channel_message_counts[channel.id] == len(sent[topic])
    lt = [msg.log_time for _, _, msg in got["sim/state"]]
    assert lt == sorted(lt) and lt[0] == epoch
    assert [msg.data for _, _, msg in got["sim/state/rejected"]] == [garbage]
    assert got["sim/state/rejected"][0][0] is None  # schemaless
    assert got["sim/state/rejected"][0][2].log_time == epoch + garbage_t
    (sc_rec,) = got["sim/scenario"]
    assert m.decode("sim/scenario", sc_rec[2].data) == info and sc_rec[2].log_time == epoch

    # every message valid against its channel's JSON Schema, with the validator the
    # schema's own `$schema` names (what a tool that reads the log picks)
    validators = {}
    n_valid = 0
    for topic, recs in got.items():
        for schema, channel, message in recs:
            if schema is None:
                continue
            v = validators.get(schema.id)
            if v is None:
                js = json.loads(schema.data)
                cls = jsonschema.validators.validator_for(js, default=None)
                assert cls is jsonschema.Draft202012Validator, (schema.name, js.get("$schema"))
                cls.check_schema(js)
                v = validators[schema.id] = cls(js)
            v.validate(json.loads(message.data))
            n_valid += 1
    assert n_valid >= sum(len(v) for v in sent.values())

    # Foxglove: the vehicle on a map (every state here: they are 2 s apart), the
    # destination, the events
    states = [m.decode("sim/state", p) for p, _ in sent["sim/state"]]
    fixes = got["foxglove/vehicle"]
    assert fixes[0][0].name == "foxglove.LocationFix" and len(fixes) == len(states)
    for (_, _, fx), st in zip(fixes, states):
        d = json.loads(fx.data)
        assert (d["latitude"], d["longitude"], d["altitude"]) == (
            st.lat_deg,
            wrap_lon(st.lon_deg),
            st.alt_m,
        )
        assert fx.log_time == epoch + st.t_ns
        assert d["timestamp"] == {"sec": fx.log_time // 10**9, "nsec": fx.log_time % 10**9}
    (dest,) = got["foxglove/destination"]
    assert dest[0].name == "foxglove.GeoJSON"
    gj = json.loads(json.loads(dest[2].data)["geojson"])
    assert gj["features"][0]["geometry"] == {"type": "Point", "coordinates": [33.0, 1.5]}
    events = [m.decode("sim/event", p) for p, _ in sent["sim/event"]]
    logs_ = [json.loads(x[2].data) for x in got["foxglove/events"]]
    assert got["foxglove/events"][0][0].name == "foxglove.Log"
    assert [d["message"].split()[0] for d in logs_] == [e.event for e in events]
    assert [x[2].log_time for x in got["foxglove/events"]] == [epoch + e.t_ns for e in events]
    assert not [
        t
        for t in got
        if t
        not in OUR_TOPICS
        + (
            "sim/scenario",
            "sim/state/rejected",
            "foxglove/vehicle",
            "foxglove/destination",
            "foxglove/events",
        )
    ], sorted(got)

    # metadata
    assert meta["scenario"]["name"] == SCENARIO
    assert meta["scenario"]["toml"] == sc.toml_text
    assert meta["scenario"]["seed"] == str(sc.seed)
    assert meta["scenario"]["epoch_ns"] == str(epoch)
    for key, dist in (
        ("reentry", "reentry"),
        ("zenoh", "eclipse-zenoh"),
        ("mcap", "mcap"),
        ("rerun", "rerun-sdk"),
        ("numpy", "numpy"),
    ):
        assert meta["versions"][key] == importlib.metadata.version(dist)
    counts = json.loads(meta["recorder"]["counts"])
    assert counts["sim/state"] == len(sent["sim/state"])
    assert json.loads(meta["recorder"]["rejected"]) == {"sim/state wrong_type": 1}

    # our reader gives the same messages back, decoded, in log_time order
    rep = ReadReport(mcap_path)
    back = list(read_mcap(mcap_path, report=rep))
    assert rep.complete and rep.undecodable == Counter()
    assert Counter(t for t, _, _ in back) == Counter(
        {t: len(v) for t, v in sent.items()} | {"sim/scenario": 1}
    )
    assert [lt for _, lt, _ in back] == sorted(lt for _, lt, _ in back)
    assert [x for t, _, x in back if t == "sim/state"] == states
    assert read_metadata(mcap_path)["scenario"]["name"] == SCENARIO

    # the .rrd: the views' entities are there
    from rerun.chunk import RrdReader

    rrd = RrdReader(rrd_path)
    rows = Counter()
    static = set()
    for chunk in rrd.stream().to_chunks():
        if chunk.is_static:
            static.add(chunk.entity_path)
        else:
            rows[chunk.entity_path] += chunk.num_rows
    for path in (
        "/plots/altitude_km",
        "/plots/speed_kmps",
        "/plots/fpa_deg",
        "/plots/load_g",
        "/plots/heat_rate_wpcm2",
        "/plots/temperature_k",
        "/plots/alpha_deg",
        "/plots/bank_deg",
        "/world/vehicle",
    ):
        assert rows[path] == len(states), (path, rows[path])
    assert rows["/world/trajectory"] >= 10
    assert rows["/events"] == len(events) + 1  # + the sim/command
    assert rows["/plots/loop_ms"] == len(sent["sim/status"])
    assert {"/world/planet", "/world/planet/graticule", "/world/destination"} <= static
    assert rrd.blueprints(), "no default blueprint in the .rrd"


def test_sigkill_leaves_a_file_recovered_up_to_the_last_second(tmp_path):
    sc = load(SCENARIO)
    sim = Simulation(sc)
    epoch = time.time_ns()
    sid, ep = new_session_id(), bus.free_tcp_endpoint()
    mcap_path = str(tmp_path / "killed.mcap")
    sent, sent_wall = [], []
    with recorder(tmp_path, sid, ep, "--mcap", mcap_path) as proc, zenoh_session(ep) as z:
        token = z.liveliness().declare_token(m.alive_key(sid, "sim", "test"))
        queryable = serve_scenario(z, sid, sc.info(epoch))
        wait_for_token(z, m.alive_key(sid, "recorder", "t"), proc, tmp_path)
        pub = publishers(z, sid)["sim/state"]
        period = 1.0 / sc.rate_hz
        t0 = time.monotonic()
        for i in range(int(3.0 * sc.rate_hz)):  # 3 s at 50 Hz, on absolute deadlines
            sim.tick()
            st = sim.state_message()
            pub.put(m.encode(st))
            sent.append(st)
            sent_wall.append(time.monotonic())
            time.sleep(max(0.0, t0 + (i + 1) * period - time.monotonic()))
        kill_at = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        del queryable, token
    with open(mcap_path, "rb") as f, pytest.raises(Exception):
        list(make_reader(f).iter_messages())  # no footer: the plain reader fails
    rep = ReadReport(mcap_path)
    back = [x for t, _, x in read_mcap(mcap_path, report=rep, warn=False) if t == "sim/state"]
    assert not rep.complete and rep.error
    assert "lost" in rep.lost()
    assert back == sent[: len(back)], "recovered states are not the first ones sent"
    older = sum(1 for w in sent_wall if w < kill_at - 1.0)
    assert len(back) >= older, (len(back), older, len(sent), rep.lost())
    assert read_metadata(mcap_path)["scenario"]["name"] == SCENARIO


@pytest.mark.parametrize("how", ["sim_token_lost", "sigterm"])
def test_recorder_closes_cleanly_when_the_sim_goes_or_on_sigterm(tmp_path, how):
    sc = load(SCENARIO)
    sim = Simulation(sc)
    sid, ep = new_session_id(), bus.free_tcp_endpoint()
    mcap_path = str(tmp_path / f"{how}.mcap")
    sent = []
    with recorder(tmp_path, sid, ep, "--mcap", mcap_path) as proc, zenoh_session(ep) as z:
        token = z.liveliness().declare_token(m.alive_key(sid, "sim", "test"))
        queryable = serve_scenario(z, sid, sc.info(time.time_ns()))
        wait_for_token(z, m.alive_key(sid, "recorder", "t"), proc, tmp_path)
        pub = publishers(z, sid)["sim/state"]
        for _ in range(20):
            sim.tick()
            st = sim.state_message()
            pub.put(m.encode(st))
            sent.append(st)
        time.sleep(0.3)
        t_stop = time.monotonic()
        if how == "sim_token_lost":
            token.undeclare()
        else:
            proc.send_signal(signal.SIGTERM)
        rc = wait_exit(proc, tmp_path, 15)
        stop_s = time.monotonic() - t_stop
        del queryable
    assert rc == 0, logs(tmp_path)
    assert stop_s < 5
    with open(mcap_path, "rb") as f:
        r = make_reader(f)
        assert r.get_summary() is not None
        datas = [msg.data for _, ch, msg in r.iter_messages(topics=["sim/state"])]
    assert datas == [m.encode(s) for s in sent]
    stopped = read_metadata(mcap_path)["recorder"]["stopped"]
    assert ("sim token test gone" if how == "sim_token_lost" else "signal SIGTERM") in stopped
