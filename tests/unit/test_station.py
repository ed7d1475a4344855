"""The browser station without a browser: the footprint in the track frame (webview.py),
and the server's door and input checks (station.py) through a real aiohttp server and
real console links (zenoh sessions with no sim: nothing to fly, everything to refuse)."""

from __future__ import annotations

import asyncio
import json
import math
import socket
import subprocess

import pytest
from aiohttp.test_utils import TestClient, TestServer

from contract import messages as M
from pilot_console import station as S
from pilot_console import webview as W
from tests.conftest import BIN

R_EARTH = 6.371e6
KM_PER_DEG = R_EARTH * math.pi / 180 / 1000


def _footprint(**kw):
    """3 α × 3 σ around (0°, 0°), landing east of it (the vehicle heads east): α moves
    the landing downrange, σ across (positive σ to the right, south)."""
    alphas, banks = [20.0, 40.0, 60.0], [-30.0, 0.0, 30.0]
    lat, lon, flags = [], [], []
    for a in alphas:
        for b in banks:
            lat.append(-b / 30.0)
            lon.append(10.0 + a / 20.0)
            flags.append(0)
    fields = dict(
        step=100,
        t_ns=2_000_000_000,
        alphas_deg=alphas,
        banks_deg=banks,
        landing_lat_deg=lat,
        landing_lon_deg=lon,
        peak_load_g=[3.0] * 9,
        flags=flags,
        boundary=[(1.0, 11.0), (1.0, 13.0), (-1.0, 13.0), (-1.0, 11.0)],
        destination_lat_deg=0.5,
        destination_lon_deg=12.0,
        destination_inside=True,
        current_lat_deg=0.0,
        current_lon_deg=12.0,
        density_factor=1.0,
        trajectories=9,
        compute_ms=1.0,
    )
    fields.update(kw)
    return M.make(M.GuidanceFootprint, **fields)


def test_angle_labels_name_the_value():
    assert W.deg_label(63.0) == "63°"
    assert W.deg_label(62.5) == "62.5°"
    assert W.deg_label(-66.6667, signed=True) == "-66.7°"
    assert W.deg_label(13.3333, signed=True) == "+13.3°"
    assert W.deg_label(-0.01, signed=True) == "0°"


def test_the_footprint_in_the_vehicles_track_frame():
    fp = _footprint()
    to = W.D.track_frame(0.0, 0.0, 90.0, R_EARTH)  # heading east
    v = W.footprint_view(fp, to, history=[fp.boundary])
    # downrange: the landings east of the vehicle; left of the track (north) positive
    x, y = v["destination"]
    assert x == pytest.approx(12.0 * KM_PER_DEG, rel=1e-3)
    assert y == pytest.approx(0.5 * KM_PER_DEG, rel=1e-2)
    assert v["current"][1] == pytest.approx(0.0, abs=1e-6)
    # every line labelled with its value: three constant α and three constant σ
    lines = {(ln["kind"], ln["label"]) for ln in v["lines"]}
    assert lines == {
        ("alpha", "α 20°"),
        ("alpha", "α 40°"),
        ("alpha", "α 60°"),
        ("bank", "σ -30°"),
        ("bank", "σ 0°"),
        ("bank", "σ +30°"),
    }
    # positive σ (right) lands right of the track: y < 0
    assert v["points"][2][1] < 0 < v["points"][0][1]
    assert len(v["history"]) == 1 and v["history"][0] == v["boundary"]
    json.dumps(v, allow_nan=False)  # what the server sends


def test_skipped_trims_break_the_lines_and_over_limit_trims_are_marked():
    flags = [0] * 9
    flags[4] = M.FLAG_SKIP  # the middle trim (α 40°, σ 0°) skips out
    flags[0] = M.FLAG_LOAD
    v = W.footprint_view(_footprint(flags=flags), W.D.track_frame(0.0, 0.0, 90.0, R_EARTH))
    assert v["points"][4] is None
    assert v["over"][0] and not any(v["over"][1:])
    by = {ln["label"]: ln["runs"] for ln in v["lines"]}
    # a line of three with a hole in the middle has no run of two: not drawn
    assert "α 40°" not in by and by["α 20°"] == [[0, 1, 2]]
    assert "σ 0°" not in by and by["σ -30°"] == [[0, 3, 6]]


def test_a_bank_only_footprint_has_its_rungs_of_constant_bank():
    banks = [-60.0, -30.0, 0.0, 30.0, 60.0]
    fp = _footprint(
        alphas_deg=[25.0],
        banks_deg=banks,
        landing_lat_deg=[-b / 30.0 for b in banks],
        landing_lon_deg=[12.0 - abs(b) / 60.0 for b in banks],
        peak_load_g=[3.0] * 5,
        flags=[0] * 5,
    )
    v = W.footprint_view(fp, W.D.track_frame(0.0, 0.0, 90.0, R_EARTH))
    assert v["bank_only"]
    labels = sorted(ln["label"] for ln in v["lines"])
    assert labels == ["|σ| 30°", "|σ| 60°", "α 25°"]


def test_a_capsules_many_rungs_are_thinned_to_a_readable_few():
    banks = [-180.0 + 5.0 * k for k in range(73)]  # every 5°, from -180° to +180°
    fp = _footprint(
        alphas_deg=[20.0],
        banks_deg=banks,
        landing_lat_deg=[-b / 90.0 for b in banks],
        landing_lon_deg=[12.0 - abs(b) / 180.0 for b in banks],
        peak_load_g=[3.0] * 73,
        flags=[0] * 73,
    )
    v = W.footprint_view(fp, W.D.track_frame(0.0, 0.0, 90.0, R_EARTH))
    rungs = [ln["value_deg"] for ln in v["lines"] if ln["kind"] == "bank"]
    assert 6 <= len(rungs) <= W.MAX_RUNGS
    assert rungs == sorted(rungs) and all(r % 15 == 0 for r in rungs), rungs
    assert all(ln["label_at"] == "ends" for ln in v["lines"] if ln["kind"] == "bank")


def test_the_ground_track_keeps_a_point_every_few_km_and_starts_over_on_a_reset():
    g = W.GroundTrack(R_EARTH)

    class St:  # the fields GroundTrack reads of a SimState
        def __init__(self, t_s, lon):
            self.t_ns, self.lat_deg, self.lon_deg, self.heading_deg = int(t_s * 1e9), 0.0, lon, 90.0

    for k in range(100):
        g.update(St(k * 0.1, k * 0.001))  # 0.11 km a step
    assert 4 <= len(g.points) <= 7
    assert g.points[-1][0] == pytest.approx(99 * 0.001 * KM_PER_DEG, abs=W.TRACK_STEP_KM)
    g.update(St(0.0, 5.0))  # the sim went back: a new track from there
    assert g.points == [[0.0, 0.0]]


# -- the server -------------------------------------------------------------------------
async def _with_station(config, body):
    st = S.Station(config, log=lambda msg: None)
    async with TestClient(TestServer(st.app)) as client:
        out = await body(st, client)
        await st.drain()  # every tab's link closed before the server goes
        assert not st.tabs and not st._closing
        return out


def _config(**kw):
    return S.StationConfig(session="unit-station-nosim", guidance_expected=False, **kw)


async def _frame(ws, timeout=10.0):
    while True:
        m = await asyncio.wait_for(ws.receive_json(), timeout)
        if m.get("type") == "frame":
            return m


def test_tokens_and_origins():
    async def body(st, client):
        assert (await client.get("/")).status == 403
        assert (await client.get("/?token=nope")).status == 403
        ok = await client.get("/?token=s3cret")
        assert ok.status == 200 and "station.js" in await ok.text()
        assert (await client.get("/static/station.js")).status == 200
        assert (await client.get("/ws?token=nope")).status == 403
        # a WebSocket from a page of another origin is refused, with the right token
        r = await client.get(
            "/ws?token=s3cret",
            headers={
                "Origin": "http://evil.example",
                "Connection": "Upgrade",
                "Upgrade": "websocket",
            },
        )
        assert r.status == 403

    asyncio.run(_with_station(_config(token="s3cret"), body))
    assert S.is_loopback("127.0.0.1") and S.is_loopback("::1") and S.is_loopback("localhost")
    assert not S.is_loopback("0.0.0.0") and not S.is_loopback("192.168.1.4")
    assert S.token_for("127.0.0.1") is None and len(S.token_for("0.0.0.0")) >= 16
    pilot, observer = S.urls(_config(bind="10.1.2.3", token="T"), 8765)
    assert pilot == "http://10.1.2.3:8765/?token=T"
    assert observer == "http://10.1.2.3:8765/?token=T&role=observer"


def test_bad_input_is_refused_and_counted_and_a_tab_that_does_not_hold_control_is_told():
    async def body(st, client):
        ws = await client.ws_connect("/ws")
        f = await _frame(ws)
        assert f["me"] == "web-1" and f["role"] == "OBSERVER" and f["state"] is None
        assert ["info", "waiting for the sim"] in f["warnings"]
        for bad in (
            "not json",
            "[1, 2]",
            json.dumps({"t": "key", "action": "selfdestruct"}),
            json.dumps({"t": "key", "action": "alpha", "steps": 1000}),
            json.dumps({"t": "key", "action": "alpha", "steps": True}),
            json.dumps({"t": "move", "dalpha_deg": float("nan"), "dbank_deg": 0}),
            json.dumps({"t": "move", "dalpha_deg": 0, "dbank_deg": 500}),
            json.dumps({"t": "move", "dalpha_deg": "1", "dbank_deg": 0}),
            json.dumps({"t": "ack", "seq": 10**9}),
            json.dumps({"t": "warp"}),
        ):
            await ws.send_str(bad)
        await ws.send_bytes(b"\x00\x01")
        await ws.send_json({"t": "key", "action": "alpha", "steps": 1})

        async def refused():
            while True:
                f = await _frame(ws)
                await ws.send_json({"t": "ack", "seq": f["seq"]})
                if f["server"]["refused"] == 11 and f["note"]:
                    return f

        f = await asyncio.wait_for(refused(), 15)
        assert f["note"] == "control is with nobody (t: take it when free)"
        (tab,) = st.tabs
        reasons = dict(tab.link.health.rejected_by_reason)
        assert reasons == {
            "station/input malformed_json": 2,
            "station/input bad_key": 3,
            "station/input bad_move": 3,
            "station/input bad_ack": 1,
            "station/input unknown_message": 1,
            "station/input not_text": 1,
        }
        # a second tab is its own pilot; an observer tab is told it sends nothing
        ws2 = await client.ws_connect("/ws?role=observer")
        f2 = await _frame(ws2)
        assert f2["me"] == "web-observer-1" and f2["observer"]
        await ws2.send_json({"t": "key", "action": "take"})

        async def told():
            while True:
                f = await _frame(ws2)
                await ws2.send_json({"t": "ack", "seq": f["seq"]})
                if f["note"]:
                    return f["note"]

        assert await asyncio.wait_for(told(), 15) == "observer: sends nothing"
        await ws2.send_json({"t": "leave"})
        assert (await ws2.receive()).type.name in ("CLOSE", "CLOSED", "CLOSING")
        await ws.close()

    asyncio.run(_with_station(_config(), body))


def test_a_tab_that_draws_nothing_is_sent_nothing_more():
    async def body(st, client):
        ws = await client.ws_connect("/ws")
        got = [await _frame(ws), await _frame(ws, timeout=5)]  # unanswered, two go out
        with pytest.raises(asyncio.TimeoutError):
            await _frame(ws, timeout=2.5)  # the idle frames of a second: held
        (tab,) = st.tabs
        assert tab.sent_seq == 2 and tab.held >= 1
        await ws.send_json({"t": "ack", "seq": got[-1]["seq"]})
        f = await _frame(ws, timeout=5)
        assert f["seq"] == 3 and f["server"]["held"] >= 1
        await ws.close()

    asyncio.run(_with_station(_config(), body))


def test_wrong_input_on_the_command_line_is_one_line():
    r = subprocess.run(
        [BIN, "station", "--session", "no-such-session-here"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "no running session" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = subprocess.run(
            [BIN, "fly", "etkin-glider-earth", "--web", "--port", str(port)],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert r.returncode == 2 and "Address already in use" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_the_station_and_foxglove_never_share_a_port():
    """Their defaults differ (`fly --web --foxglove` serves both), and one port given to
    both is refused in one line before any node starts."""
    from flightlog import foxglove as fx

    assert S.DEFAULT_PORT != fx.DEFAULT_PORT
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = subprocess.run(
        [BIN, "fly", "etkin-glider-earth", "--web", "--port", str(port), "--foxglove", str(port)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines() == [
        f"reentry fly: --port {port} and --foxglove {port}: the station and Foxglove's "
        "server need a port each"
    ]
