"""The Rerun views' parts: the charts' coordinates, the limit lines, the words, the
layout, and a real flight through FlightViews into an .rrd read back."""

from __future__ import annotations

import math
from collections import Counter, defaultdict

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from contract import messages as m
from flightlog import layout, words
from flightlog.charts import CorridorChart, TrackOrigin, map_axes, map_bounds, nice_step
from flightlog.limits import limit_lines
from flightlog.views import PIECE_POINTS, FlightViews
from guidance_node.footprint import TrackFrame
from simnode.physics.aero import newtonian_delta
from simnode.physics.constants import G0_MPS2
from simnode.scenario import load
from simnode.sim.simulation import Simulation
from tests.conftest import guidance_command


# -- the charts -------------------------------------------------------------------------
def test_track_origin_is_guidance_s_track_frame_in_km():
    rng = np.random.default_rng(7)
    for lat0, lon0, hdg in ((0.0, 0.0, 90.0), (-10.0, -175.0, 60.0), (40.0, 120.0, 300.0)):
        o = TrackOrigin(lat0, lon0, hdg, 6_371_000.0)
        f = TrackFrame(lat0, lon0, hdg, 6_371_000.0)
        lat = lat0 + rng.uniform(-20, 20, 50)
        lon = lon0 + rng.uniform(-40, 40, 50)
        along, cross = f.coords(lat, lon)
        km = o.km(lat, lon)
        np.testing.assert_allclose(km[:, 0], along / 1e3, atol=1e-6)
        np.testing.assert_allclose(km[:, 1], cross / 1e3, atol=1e-6)


def test_track_origin_signs_ahead_and_left():
    o = TrackOrigin(0.0, 0.0, 90.0, 6_371_000.0)  # eastbound on the equator
    (along, right), (_, north), (_, south) = o.km([0.0, 1.0, -1.0], [10.0, 0.0, 0.0])
    assert along == pytest.approx(6371.0 * math.radians(10.0))
    assert right == pytest.approx(0.0, abs=1e-9)
    assert north < 0 < south  # north of an eastbound track is left of it: up on the chart


def test_map_frame_holds_its_points_at_the_view_s_shape():
    b = map_bounds(np.array([[0.0, 0.0], [3670.0, -167.0]]), aspect=1.6)
    assert b.x_min < 0 < 3670 < b.x_max and b.y_min < -167 < 0 < b.y_max
    assert (b.x_max - b.x_min) / (b.y_max - b.y_min) == pytest.approx(1.6)
    axes = map_axes(b)
    assert "1,000 km" in axes.labels and "entry track" in axes.labels
    assert any(t.endswith("left") for t in axes.labels)


def test_nice_steps_and_the_corridor_box():
    assert [nice_step(s) for s in (6.0, 700.0, 4600.0, 13.0)] == [1.0, 200.0, 1000.0, 5.0]
    c = CorridorChart.for_entry(7912.9, 121_920.0)
    assert c.v_max_kmps == 9.0 and c.h_max_km >= 128.0
    xy = c.xy([0.0, 9000.0], [0.0, c.h_max_km * 1e3])
    np.testing.assert_allclose(xy, [[0.0, 0.0], [160.0, -100.0]])  # altitude up: y down


# -- the limit lines ----------------------------------------------------------------------
def test_load_line_is_where_the_glider_pulls_its_limit():
    """Against the Newtonian delta by hand: 0.5 ρ V² (S/m) √(CL² + CD²) / g0 = 10 g."""
    sc = load("etkin-glider-earth")
    model, v = sc.model, sc.model.vehicle
    (line,) = limit_lines(model, 63.0, False, 8000.0, n=40)
    assert line.what == "load" and line.limit == 10.0
    ok = np.isfinite(line.alt_m)
    assert ok.all()  # the glider pulls 10 g somewhere above the ground from 200 m/s
    cl, cd = newtonian_delta(math.radians(63.0), v.cd)
    rho = model.atmosphere.density(line.alt_m[ok])
    g = 0.5 * rho * line.speed_mps[ok] ** 2 * v.area_m2 / v.mass_kg * math.hypot(cl, cd) / G0_MPS2
    np.testing.assert_allclose(g, 10.0, rtol=1e-6)
    assert np.all(np.diff(line.alt_m[ok]) > 0)  # faster: the limit is reached higher up


def test_heat_line_is_sutton_graves_at_the_limit():
    sc = load("lunar-return-capsule")
    model = sc.model
    lines = {ln.what: ln for ln in limit_lines(model, sc.alpha_deg, False, 12_000.0, n=40)}
    heat = lines["heat rate"]
    assert heat.limit == model.heat_limit_wpm2 > 0
    ok = np.isfinite(heat.alt_m)
    assert not ok[0] and ok[-1]  # slow, the capsule stays under 500 W/cm² even at sea level
    rho = model.atmosphere.density(heat.alt_m[ok])
    k, rn = model.planet.sutton_graves_k, model.vehicle.nose_radius_m
    q = k * np.sqrt(rho / rn) * heat.speed_mps[ok] ** 3
    np.testing.assert_allclose(q, heat.limit, rtol=1e-6)


# -- the words ----------------------------------------------------------------------------
def _event(name, value=0.0, detail=""):
    return m.make(m.SimEvent, step=1, t_ns=0, event=name, value=value, detail=detail)


@pytest.mark.parametrize(
    "name,value,text",
    [
        ("entry_interface", 7912.9, "entry interface at 7.91 km/s"),
        ("end_of_entry", 288.0, "end of entry at 288 m/s"),
        ("first_dip", 72293.6, "first dip 72.3 km"),
        ("load_limit_start", 10.0, "load limit start: over 10.0 g"),
        ("load_limit_end", 12.34, "load limit end: 12.3 s over it"),
        ("heat_limit_start", 5e6, "heat limit start: over 500 W/cm²"),
        ("match_point", 30_100.0, "match point at 30.1 km"),
        ("jettison", 0.0, "drag body jettisoned"),
        ("pilot_joined", 0.0, "pilot joined"),
    ],
)
def test_events_say_their_value_with_its_unit(name, value, text):
    assert words.event_words(_event(name, value)) == text


def test_event_details_and_the_abort_line():
    assert words.event_words(_event("pilot_joined", detail="pilot-1")) == "pilot joined (pilot-1)"
    line = "lockstep aborted at step 12: no control from pilot 'p' within 10 s"
    assert words.event_words(_event("aborted", 12.0, line)) == line


def _command(**kw):
    fields = dict(
        alpha_deg=63.0,
        bank_deg=20.0,
        predicted_lat_deg=1.5,
        predicted_lon_deg=33.0,
        predicted_miss_m=200.0,
        miss_along_m=-200.0,
        miss_cross_m=10.0,
        current_lat_deg=1.6,
        current_lon_deg=33.1,
        current_miss_m=13_000.0,
        current_miss_along_m=12_300.0,
        current_miss_cross_m=-4_100.0,
        peak_load_g=2.0,
        peak_heat_rate_wpm2=6e5,
        time_to_go_s=600.0,
        iterations=3,
        trajectories=12,
        compute_ms=5.0,
    )
    fields.update(kw)
    return guidance_command(**fields)


def test_the_miss_in_words():
    assert (
        words.landing_words(_command()) == "MISS now 12.3 km long, 4.1 km left · rec 0.2 km short"
    )
    skips = _command(current_lat_deg=None, current_lon_deg=None, current_miss_m=None)
    assert words.landing_words(skips).startswith("MISS now no landing (skips out)")
    far = _command(reason="too_long", miss_along_m=612_000.0, miss_cross_m=0.0)
    assert words.landing_words(far).endswith("rec 612 km long (out of reach: too long)")
    assert words.landing_words(_command(predicted_miss_m=None)).startswith("no destination")
    assert words.miss_words(20.0, -30.0) == "on target"


def test_limit_margins_in_words():
    assert words.limit_words("LOAD", 2.1, 2.32, 435.0, 10.0, "g") == (
        "LOAD 2.10 g · peak 2.32 g at 435 s · 23 % of the 10 g limit"
    )
    assert words.limit_words("HEAT", 1.0, 65.2, 138.0, None, "W/cm²").endswith("no limit set")


# -- the layout ---------------------------------------------------------------------------
def _views(part):
    if isinstance(part, rrb.Blueprint):
        yield from _views(part.root_container)
    elif isinstance(part, rrb.View):
        yield part
    else:
        for p in part.contents:
            yield from _views(p)


def test_the_layout_lays_out_the_loop_jitter_only_in_real_time():
    lock = {v.origin: v for v in _views(layout.blueprint(layout.LayoutSpec(realtime=False)))}
    real = {v.origin: v for v in _views(layout.blueprint(layout.LayoutSpec(realtime=True)))}
    assert layout.LOOP not in lock and layout.LOOP in real
    assert set(real) - set(lock) == {layout.LOOP}
    for path in (layout.MAP, layout.CORRIDOR, layout.WORLD, layout.STATUS, layout.EVENTS):
        assert path in lock, path
    assert "× 20" in lock[layout.WORLD].name


def test_every_time_series_shows_the_whole_flight():
    spec = layout.LayoutSpec(realtime=True)
    plots = [v for v in _views(layout.blueprint(spec)) if isinstance(v, rrb.TimeSeriesView)]
    assert len(plots) == len(layout.PLOTS) + 1
    for v in plots:
        assert {"TimeAxis", "VisibleTimeRanges"} <= set(v.properties), v.name


# -- a flight through the views -----------------------------------------------------------
def _status(st: m.SimState, clock: str) -> m.SimStatus:
    return m.make(
        m.SimStatus,
        step=st.step,
        t_ns=st.t_ns,
        clock=clock,
        rate_hz=10.0,
        paused=False,
        overruns=0,
        jitter_p50_ms=0.1,
        jitter_p99_ms=0.4,
        jitter_max_ms=1.0,
        real_time_factor=1.0,
        controls_accepted=0,
        controls_rejected=0,
        controls_clamped=0,
        rejected_by_reason={},
        pilot_id=None,
        pilots=[],
        pilot_silent=False,
    )


def _fly_into_rrd(path, clock: str, every: int = 20) -> dict:
    """etkin-glider-earth flown by the sim to the end, every `every`-th state, its
    events, a status every 100 states and a guidance command every 50, into an .rrd."""
    sc = load("etkin-glider-earth")
    sim = Simulation(sc)
    rec = rr.RecordingStream("reentry-test", recording_id=f"views-{clock}")
    rec.set_sinks(rr.FileSink(str(path)), default_blueprint=layout.blueprint())
    fv = FlightViews(rec, live=False)
    fv.log("sim/scenario", sc.info(0))
    states = 0
    fv.log("sim/state", sim.state_message())
    for e in sim.events:  # the entry interface, at the start
        fv.log(
            "sim/event",
            m.make(m.SimEvent, step=0, t_ns=0, event=e["event"], value=e["value"]),
        )
    while not sim.done:
        for e in sim.tick():
            ev = m.make(
                m.SimEvent,
                step=sim.tick_index,
                t_ns=round(e["t_s"] * 1e9),
                event=e["event"],
                value=e["value"],
            )
            fv.log("sim/event", ev)
        if sim.tick_index % every == 0 or sim.done:
            st = sim.state_message()
            fv.log("sim/state", st)
            states += 1
            if states % 100 == 0:
                fv.log("sim/status", _status(st, clock))
            if states % 50 == 0:
                fv.log("guidance/command", _command(step=st.step, t_ns=st.t_ns))
    fv.close()
    rec.flush()
    rec.disconnect()
    rows, static, texts = Counter(), set(), defaultdict(list)
    reader = RrdReader(str(path))
    for c in reader.stream().to_chunks():
        if c.is_static:
            static.add(c.entity_path)
        else:
            rows[c.entity_path] += c.num_rows
        rb = c.to_record_batch()
        for name in ("TextLog:text", "TextDocument:text"):
            if name in rb.schema.names:
                texts[c.entity_path] += [x for v in rb.column(name).to_pylist() for x in v]
    return {"rows": rows, "static": static, "texts": texts, "states": states + 1, "rrd": reader}


@pytest.fixture(scope="module")
def lockstep_rrd(tmp_path_factory):
    return _fly_into_rrd(tmp_path_factory.mktemp("views") / "lockstep.rrd", "lockstep")


def test_a_flight_fills_the_charts(lockstep_rrd):
    rows, static = lockstep_rrd["rows"], lockstep_rrd["static"]
    n = lockstep_rrd["states"]
    assert rows["/world/vehicle"] == n and rows["/plots/altitude_km"] == n
    for path in ("/map/track", "/corridor/flown", "/world/trajectory", "/map/vehicle"):
        assert rows[path] > 50, path
    assert rows["/plots/miss_km"] > 2 and rows["/map/landing/now"] == rows["/plots/miss_km"]
    assert rows["/corridor/limits/load"] >= 1 and rows["/corridor/peaks"] >= 1
    assert {"/map/destination", "/map/legend", "/corridor/grid/ticks", "/world/planet"} <= static
    assert len(lockstep_rrd["rrd"].blueprints()) == 2  # the default, then the flight's


def test_growing_paths_cost_their_points_once(lockstep_rrd):
    """The track's pieces: each full piece logged once, so the points logged are a
    small multiple of the points, not their square."""
    rows = lockstep_rrd["rows"]
    pieces = [p for p in rows if p.startswith("/map/track/")]
    assert pieces and all(rows[p] == 1 for p in pieces)
    points = rows["/map/track"]  # one row a second: a point a second
    assert len(pieces) == (points - 1) // (PIECE_POINTS - 1) or len(pieces) == points // (
        PIECE_POINTS - 1
    )


def test_lockstep_logs_no_loop_jitter_and_events_have_units(lockstep_rrd):
    rows, texts = lockstep_rrd["rows"], lockstep_rrd["texts"]
    assert "/plots/loop_ms" not in rows and "/plots/loop_ms" not in lockstep_rrd["static"]
    events = texts["/events"]
    assert "entry interface at 7.91 km/s" in events
    assert any(t.startswith("first dip ") and t.endswith(" km") for t in events), events
    assert any(t.startswith("end of entry at ") for t in events), events
    assert texts["/events/scenario"] == [
        "scenario etkin-glider-earth: etkin-glider at earth, 50 Hz, seed 0"
    ]
    status = texts["/status"]
    assert status[-1].startswith("**MISS** now 12.3 km long, 4.1 km left"), status[-1]
    assert "**LOAD** " in status[-1] and "of the 10 g limit" in status[-1]
    assert "**HEAT RATE** " in status[-1] and "no limit set" in status[-1]


def test_real_time_logs_the_loop_jitter(tmp_path):
    got = _fly_into_rrd(tmp_path / "realtime.rrd", "realtime", every=100)
    assert got["rows"]["/plots/loop_ms"] >= 1 and "/plots/loop_ms" in got["static"]
    assert len(got["rrd"].blueprints()) == 3  # the default, the flight's, with the jitter
