"""Guidance logic, no bus: predictor, density estimate, footprint, steering, CLI."""

import argparse
import dataclasses
import json
import math

import numpy as np
import pytest

from guidance_node import Predictor, initial_state, steer
from guidance_node import cli as guidance_cli
from guidance_node.footprint import footprint, point_in_polygon
from guidance_node.predictor import GUIDANCE_DT_S, wind_weight
from simnode.physics.frames import great_circle_m
from simnode.physics.integrate import fly_rows
from simnode.physics.layout import (
    K_OUTCOME,
    K_PEAK_LOAD,
    K_PEAK_Q,
    OUT_LANDED,
    OUT_SKIPPED_OUT,
    OUTCOME_NAMES,
    P_DENS_FACTOR,
)
from simnode.scenario import load
from simnode.sim.simulation import Simulation
from simnode.sim.trajectory import fly

PRESETS = ("etkin-glider-earth", "lunar-return-capsule")

# destinations the steering reaches to < 1 km (the capsule's lie on its constant-bank
# lines at its trim α = 20°: σ = +70° and −70° from the scenario's start)
REACHABLE = {
    "etkin-glider-earth": [(1.5, 33.0), (5.0, 60.0), (-8.0, 45.0)],
    "lunar-return-capsule": [(0.111, -152.476), (4.672, -156.146)],
}


def _at_guidance_step(sc):
    """The scenario with the sim stepping at the guidance step (one step a tick)."""
    return dataclasses.replace(sc, dt_s=GUIDANCE_DT_S, substeps=1)


@pytest.fixture(scope="module")
def fps():
    out = {}
    for name in PRESETS:
        sc = load(name)
        pr = Predictor(sc)
        out[name] = (sc, pr, footprint(pr))
    return out


# --------------------------------------------------------------------------- predictor


@pytest.mark.parametrize("name", PRESETS)
def test_footprint_landing_points_are_the_sims(fps, name):
    """Same code: every grid trim lands where fly_rows puts it at the guidance step, and a
    sample of them where `reentry trajectory`'s fly() does (the sim ticking at that step)."""
    sc, pr, fp = fps[name]
    g = fp.grid
    trims = list(zip(g.alpha_deg, g.bank_deg))
    X, A, K = fly_rows(sc.model, [sc.initial(a, b) for a, b in trims], GUIDANCE_DT_S)
    from guidance_node.predictor import landing_lat_lon

    lat, lon = landing_lat_lon(X)
    assert np.array_equal(g.outcome, K[:, K_OUTCOME].astype(int))
    assert np.array_equal(g.lat_deg, lat) and np.array_equal(g.lon_deg, lon)
    assert np.array_equal(g.peak_load_g, K[:, K_PEAK_LOAD])
    assert np.array_equal(g.peak_heat_rate_wpm2, K[:, K_PEAK_Q])
    sc2 = _at_guidance_step(sc)
    for k in range(0, len(trims), 13):
        s, _ = fly(sc2, float(g.alpha_deg[k]), float(g.bank_deg[k]))
        assert s["outcome"] == OUTCOME_NAMES[g.outcome[k]]
        assert s["landing_lat_deg"] == pytest.approx(g.lat_deg[k], abs=1e-9)
        assert s["landing_lon_deg"] == pytest.approx(g.lon_deg[k], abs=1e-9)
        assert s["peak_load_g"] == pytest.approx(g.peak_load_g[k], rel=1e-12)


def test_footprint_flags_follow_the_trackers(fps):
    for sc, pr, fp in fps.values():
        g = fp.grid
        assert np.array_equal(g.skipped_out, g.outcome == OUT_SKIPPED_OUT)
        assert np.array_equal(g.over_load, g.peak_load_g > sc.model.load_limit_g)
        assert np.array_equal(
            g.valid, (g.outcome == OUT_LANDED) & ~g.over_load & ~g.over_heat & ~g.near_skip
        )
        row = fp.trims()[0]
        assert set(row) >= {
            "alpha_deg",
            "bank_deg",
            "landing_lat_deg",
            "landing_lon_deg",
            "outcome",
            "peak_load_g",
            "peak_heat_rate_wpm2",
            "skipped_out",
            "over_load_limit",
            "over_heat_limit",
        }


@pytest.mark.parametrize(
    "name,t_state", [("etkin-glider-earth", 120.0), ("lunar-return-capsule", 40.0)]
)
def test_prediction_from_a_live_state_is_the_sims_future(name, t_state):
    """Start rows from a sim state (heat load, heat-sink temperature, entered flag, clock)
    and the slew of the actuator from the current attitude to the new trim: the
    prediction is what the sim does from there when commanded that trim."""
    sc = _at_guidance_step(load(name))
    sim = Simulation(sc)
    while sim.t_s < t_state - 1e-9:
        sim.tick()
    obs = sim.observe()
    assert obs["phase"] == "entry" and obs["heat_load_jpm2"] > 0
    trim = (sc.alpha_deg - 5.0, -40.0)
    pr = Predictor(sc)
    p = pr.predict(obs, [trim])
    sim.command(*trim)
    while not sim.done:
        sim.tick()
    s = sim.summary()
    R = sc.model.planet.radius_m
    assert s["outcome"] == p.outcome_name(0)
    assert (
        great_circle_m(s["landing_lat_deg"], s["landing_lon_deg"], p.lat_deg[0], p.lon_deg[0], R)
        < 1.0
    )
    assert s["time_of_flight_s"] == pytest.approx(p.t_end_s[0], abs=1e-6)
    assert s["heat_load_jpm2"] == pytest.approx(p.heat_load_jpm2[0], rel=1e-6)
    # without the slew (attitude at the trim at once) it lands elsewhere
    q = pr.predict(obs, [trim], slew=False)
    assert great_circle_m(q.lat_deg[0], q.lon_deg[0], p.lat_deg[0], p.lon_deg[0], R) > 100.0


def test_predictor_reads_sim_state_messages():
    """A SimState off the bus (t_ns, attributes) predicts as the observe() dict does."""
    sc = _at_guidance_step(load("lunar-return-capsule"))
    sim = Simulation(sc)
    for _ in range(30):
        sim.tick()
    msg, obs = sim.state_message(), sim.observe()
    pr = Predictor(sc)
    trims = [(20.0, 60.0), (20.0, -80.0)]
    a, b = pr.predict(msg, trims), pr.predict(obs, trims)
    assert np.array_equal(a.lat_deg, b.lat_deg) and np.array_equal(a.lon_deg, b.lon_deg)
    assert a.t_end_s[0] == pytest.approx(b.t_end_s[0], abs=1e-6)
    assert pr.measured_ratio(msg) == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize(
    "name,factor", [("etkin-glider-earth", 1.2), ("lunar-return-capsule", 0.8)]
)
def test_density_estimate_recovers_the_true_factor(name, factor):
    """The world flies at density_factor ≠ 1; the predictor only sees the sensed load and
    recovers the factor from it, and with it predicts where the vehicle really lands."""
    sc = load(name).with_rate(1.0)
    sc = dataclasses.replace(sc, model=sc.model.with_(density_factor=factor))
    pr = Predictor(sc)
    assert pr.model.density_factor == 1.0 and pr.p[P_DENS_FACTOR] == 1.0  # not told
    sim = Simulation(sc)
    t_end = {"etkin-glider-earth": 300.0, "lunar-return-capsule": 120.0}[name]
    assert pr.update(sim.observe()) == 1.0  # no drag yet: the prior
    while sim.t_s < t_end:
        sim.tick()
        pr.update(sim.observe())
    assert pr.density_samples > 30
    # the raw ratio is exact but for the α-bias estimate (none here) from states
    # finite-differenced at 1 Hz: within 0.02° of zero, 1e-4 on the ratio
    assert abs(pr.alpha_bias_deg) < 0.02 and pr.ld_samples > 30
    assert pr.last_ratio == pytest.approx(factor, rel=1e-4)
    assert pr.density_factor == pytest.approx(factor, rel=0.02)
    obs = sim.observe()
    trim = (sc.alpha_deg, sc.bank_deg)
    est = pr.predict(obs, [trim])
    nominal = pr.predict(obs, [trim], density_factor=1.0)
    while not sim.done:
        sim.tick()
    s = sim.summary()
    R = sc.model.planet.radius_m
    miss_est = great_circle_m(
        s["landing_lat_deg"], s["landing_lon_deg"], est.lat_deg[0], est.lon_deg[0], R
    )
    miss_nom = great_circle_m(
        s["landing_lat_deg"], s["landing_lon_deg"], nominal.lat_deg[0], nominal.lon_deg[0], R
    )
    assert miss_est < 0.1 * miss_nom and miss_est < 5_000.0


def test_density_estimate_ignores_thin_air_and_restarts_on_reset():
    sc = load("etkin-glider-earth")
    pr = Predictor(sc, tau_s=10.0)
    # 85 km: loads under LD_MIN_LOAD_G, so the α-bias estimate (which these made-up
    # states, at one speed, would feed nonsense) stays out of it
    st = {**initial_state(sc), "alt_m": 85_000.0}
    for t in (0.0, 1.0, 2.0):
        pr.update({**st, "t_s": t, "load_g": 0.04})  # below 0.05 g: no information
    assert pr.density_samples == 0 and pr.density_factor == 1.0
    model_load = 0.5 / pr.measured_ratio({**st, "load_g": 0.5})
    assert 1.5 * model_load > 0.05
    pr.update({**st, "t_s": 3.0, "load_g": 1.5 * model_load})
    pr.update({**st, "t_s": 13.0, "load_g": 1.5 * model_load})  # one time constant later
    w = wind_weight(st["speed_mps"])  # 0.71 at 7.9 km/s
    assert w == pytest.approx(0.02**2 / (0.02**2 + (100.0 / st["speed_mps"]) ** 2))
    e1 = 1.0 + (1.0 - math.exp(-0.1 * w)) * 0.5  # 1 s after the last state seen
    e2 = e1 + (1.0 - math.exp(-1.0 * w)) * (1.5 - e1)
    assert pr.density_samples == 2 and pr.ld_samples == 0 and pr.alpha_bias_deg == 0.0
    assert pr.density_factor == pytest.approx(e2, rel=1e-9)
    pr.update({**st, "t_s": 0.0, "load_g": 0.0})  # time went back: a reset
    assert pr.density_factor == 1.0 and pr.density_samples == 0


# --------------------------------------------------------------------------- footprint


def test_footprint_geometry(fps):
    for name, (sc, pr, fp) in fps.items():
        d = fp.to_dict()
        assert len(d["trims"]) == 117 and d["compute_ms"] > 0
        b = np.array(d["boundary"])
        assert b.ndim == 2 and b.shape[1] == 2 and len(b) >= 4
        assert d["destination_inside"] is True
        # every valid landing point lies inside (or on) an outline
        rings = [fp.plane.to(np.array(r)[:, 0], np.array(r)[:, 1]) for r in fp.boundaries]
        g = fp.grid
        pts = fp.plane.to(g.lat_deg[g.valid], g.lon_deg[g.valid])
        tol = 3 * np.max(np.ptp(np.vstack(rings), axis=0)) / 400  # 3 raster pixels
        inside = [
            any(point_in_polygon(p, uv) or _near_outline(p, uv, tol) for uv in rings) for p in pts
        ]
        assert all(inside), name
        # contours: one per α and σ of the grid, made of valid landing points
        assert len(d["contours"]["alpha"]) == 9 and len(d["contours"]["bank"]) == 13
        assert any(c["lines"] for c in d["contours"]["alpha"])
        assert set(d["edges"]) == {"short", "long", "left", "right"}
    # the glider's edges as Fig. 21: the short one by the load limit, the long one at
    # small bank (max L/D side), the sides at large bank
    e = fps["etkin-glider-earth"][2].edges
    assert "load_limit" in e["short"]["limited_by"]
    assert abs(e["long"]["bank_deg"]) < 20.0
    assert e["left"]["bank_deg"] < -40.0 and e["right"]["bank_deg"] > 40.0
    assert e["left"]["cross_track_m"] < -1e6 < 1e6 < e["right"]["cross_track_m"]


def _near_outline(p, poly, tol):
    from guidance_node.footprint import nearest_on_polygon

    return float(np.hypot(*(nearest_on_polygon(p, poly) - p))) < tol


def test_footprint_from_a_live_state_uses_the_estimate():
    sc = load("etkin-glider-earth")
    pr = Predictor(sc)
    pr.reset_density(1.3)
    fp = footprint(pr, initial_state(sc), n_alpha=3, n_bank=3, refine=0)
    assert fp.density_factor == 1.3 and fp.trajectories == 10
    assert fp.current["alpha_deg"] == sc.alpha_deg


# --------------------------------------------------------------------------- steering


@pytest.mark.parametrize("name", PRESETS)
def test_steering_reaches_destinations_inside(fps, name):
    sc, pr, _ = fps[name]
    R = sc.model.planet.radius_m
    for dest in REACHABLE[name]:
        fp = footprint(pr, destination=dest)
        assert fp.destination_inside, dest
        st = steer(pr, destination=dest, footprint=fp)
        assert st.reachable and st.converged and st.reason is None, (dest, st)
        assert st.predicted_miss_m < 1_000.0
        assert st.mode == ("bank_only" if name == "lunar-return-capsule" else "alpha_bank")
        # flown by the sim at the guidance step, the recommended trim lands there
        s, _ = fly(_at_guidance_step(sc), st.alpha_deg, st.bank_deg)
        assert great_circle_m(s["landing_lat_deg"], s["landing_lon_deg"], *dest, R) < 1_000.0
        assert s["peak_load_g"] == pytest.approx(st.peak_load_g, rel=1e-9)
        assert st.trajectories > 0 and st.iterations >= 1


def test_capsule_flies_its_trim_and_picks_the_side():
    sc = load("lunar-return-capsule")
    pr = Predictor(sc)
    right = steer(pr, destination=REACHABLE["lunar-return-capsule"][0])
    left = steer(pr, destination=REACHABLE["lunar-return-capsule"][1])
    assert right.alpha_deg == left.alpha_deg == sc.alpha_deg
    assert right.bank_deg == pytest.approx(70.0, abs=0.5)
    assert left.bank_deg == pytest.approx(-70.0, abs=0.5)
    # a point off the constant-bank lines: along-track matched, the cross-track residual
    # flagged
    off = steer(pr, destination=(0.5, -151.0))
    assert abs(off.along_track_miss_m) < 100.0 and not off.reachable
    assert off.reason == "sideways" and 10_000 < abs(off.cross_track_miss_m) < 60_000
    # the scenario's own destination lies 100 km left of the entry's track, between the
    # two constant-bank lines: from σ = +70° the left-hand plan lands ~150 km left of it
    # (outside the reversal lead), so the sign is held; the +75° plan matches the range
    # and lands far right of it (measured +335.7 km): the reversal to come reaches it, so
    # the recommendation reaches the destination, its prediction the point between the
    # two landings across from it
    own = steer(pr)
    assert own.bank_deg == pytest.approx(75.4, abs=1.0) and own.reachable
    assert own.reason is None and own.predicted_miss_m < 100.0
    assert abs(own.along_track_miss_m) < 100.0 and own.cross_track_miss_m == 0.0
    assert 300_000 < own.residual_m[1] < 370_000  # the constant bank's own landing


def _cand(cross_m, sign, miss_m=None):
    from guidance_node.steering import _Candidate

    return _Candidate(
        miss_m=abs(cross_m) if miss_m is None else miss_m,
        prediction=None,
        row=0,
        residual_m=np.array([[0.0, cross_m]]),
        converged=True,
        sign=sign,
    )


def test_lateral_reverses_when_the_other_sign_reaches_the_destination():
    """The bank-only lateral logic: the current sign is held until the other sign's
    range-matching landing comes to within the lead (LATERAL_REVERSE_AT deadbands) of the
    destination, or past it, then reversed; the deadband narrows with range to go; the
    other landing's trend over the last cycle calls the reversal a cycle early; no
    reversal below the lock speed; wings level picks the nearer landing. A destination
    between the two landings (both signs' landings past it, each on its own side) is held,
    not reversed every cycle."""
    from guidance_node.steering import (
        LATERAL_LOCK_SPEED_MPS,
        LATERAL_REVERSE_AT,
        _lateral,
        deadband_m,
    )

    assert deadband_m(0.0) < deadband_m(500e3) < deadband_m(2000e3)
    fast = 5.0 * LATERAL_LOCK_SPEED_MPS
    rtg = 1000e3
    lead = LATERAL_REVERSE_AT * deadband_m(rtg)
    per = {1: _cand(+200e3, 1), -1: _cand(-100e3, -1)}
    assert _lateral(per, 1, rtg, fast).sign == 1  # destination between: hold
    assert _lateral(per, -1, rtg, fast).sign == -1  # either way
    per[-1] = _cand(-0.5 * lead, -1)  # the other comes within the lead
    assert _lateral(per, 1, rtg, fast).sign == -1  # reverse
    assert _lateral(per, 1, 0.1 * rtg, fast).sign == 1  # nearer the target: not yet
    assert _lateral(per, 1, rtg, 0.5 * LATERAL_LOCK_SPEED_MPS).sign == 1  # locked
    per[-1] = _cand(+5e3, -1)  # both land right of it
    assert _lateral(per, 1, rtg, fast).sign == -1
    per[-1] = _cand(-1.5 * lead, -1)  # outside the lead ...
    assert _lateral(per, 1, rtg, fast).sign == 1
    assert _lateral(per, 1, rtg, fast, last_reached_m=-1.5 * lead).sign == 1  # ... still
    assert _lateral(per, 1, rtg, fast, last_reached_m=-3.2 * lead).sign == -1  # ... closing
    per = {1: _cand(-3e3, 1), -1: _cand(-100e3, -1)}  # both left, turning right
    assert _lateral(per, 1, rtg, fast).sign == 1
    assert _lateral(per, -1, rtg, fast).sign == 1  # turning left: reverse toward it
    assert _lateral(per, 0, rtg, fast).sign == 1  # wings level: the nearer
    assert _lateral({-1: per[-1]}, 1, rtg, fast).sign == -1  # the only range solution


@pytest.mark.parametrize(
    "name,dest,reason",
    [
        ("etkin-glider-earth", (40.0, 60.0), "sideways"),
        ("etkin-glider-earth", (0.5, 12.0), "too_short"),
        ("lunar-return-capsule", (20.0, -100.0), "too_long"),
        ("lunar-return-capsule", (-20.0, -160.0), "too_short"),
        ("lunar-return-capsule", (-4.0, -163.0), "limits"),
    ],
)
def test_steering_flags_destinations_out_of_reach(fps, name, dest, reason):
    sc, pr, _ = fps[name]
    fp = footprint(pr, destination=dest)
    assert not fp.destination_inside
    st = steer(pr, destination=dest, footprint=fp)
    assert not st.reachable and st.reason == reason and st.detail
    assert st.nearest_reachable is not None
    # the nearest reachable point is a valid landing, nearer than the trims of the grid
    if st.mode == "alpha_bank":  # no worse than the grid's best trim
        g = fp.grid
        R = sc.model.planet.radius_m
        grid_best = np.min(great_circle_m(g.lat_deg[g.valid], g.lon_deg[g.valid], *dest, R))
        assert st.predicted_miss_m <= grid_best + 1.0
    assert st.peak_load_g <= sc.model.load_limit_g and st.outcome == "landed"
    assert tuple(st.nearest_reachable) == (st.predicted_lat_deg, st.predicted_lon_deg)


def test_warm_start_skips_the_grid():
    sc = load("etkin-glider-earth")
    pr = Predictor(sc)
    first = steer(pr)
    again = steer(pr, start=(first.alpha_deg, first.bank_deg))
    assert again.reachable and again.trajectories == 3 and again.iterations == 0


# --------------------------------------------------------------------------- CLI


def test_cli_json_and_png(tmp_path, capsys):
    ap = argparse.ArgumentParser()
    guidance_cli.add_args(ap)
    png = tmp_path / "fp.png"
    rc = guidance_cli.footprint_main(
        ap.parse_args(["etkin-glider-earth", "--json", "--png", str(png)])
    )
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert {"trims", "boundary", "destination_inside", "recommended", "compute_ms"} <= set(d)
    assert {
        "alpha_deg",
        "bank_deg",
        "landing_lat_deg",
        "landing_lon_deg",
        "outcome",
        "peak_load_g",
    } <= set(d["trims"][0])
    assert d["destination_inside"] is True
    r = d["recommended"]
    assert r["predicted_miss_m"] < 1_000.0 and {"alpha_deg", "bank_deg"} <= set(r)
    assert png.stat().st_size > 20_000 and png.read_bytes()[:4] == b"\x89PNG"
    rc = guidance_cli.footprint_main(
        ap.parse_args(["lunar-return-capsule", "--destination", "20,-100"])
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "outside the footprint" in out and "too_long" in out
    assert guidance_cli.footprint_main(ap.parse_args(["nope"])) == 2
    assert (
        guidance_cli.footprint_main(ap.parse_args(["etkin-glider-earth", "--destination", "x"]))
        == 2
    )


# --------------------------------------------------------------------------- no lift, drag body

# the ballistic body allowed α 0-20° and σ ±90° (and a load limit it keeps): its coefficients
# have no lift anywhere, so neither the grid nor the bank can move its landing point
_WIDE_BALLISTIC = """
[meta]
name = "wide-ballistic"
[planet]
name = "earth"
atmosphere = "etkin1961"
rotating = false
[vehicle]
preset = "ballistic"
alpha_max_deg = 20.0
bank_max_deg = 90.0
[entry]
speed_mps = 7912.9
fpa_deg = -20.0
[end]
altitude_m = 0.0
speed_mps = 300.0
[limits]
load_g = 100.0
"""


def test_has_lift_reads_the_coefficients_not_the_name():
    from guidance_node.footprint import has_lift
    from simnode.scenario import parse

    assert has_lift(load("etkin-glider-earth").model.vehicle)
    assert has_lift(load("lunar-return-capsule").model.vehicle)
    assert not has_lift(load("ballistic-plunge").model.vehicle)
    wide = parse(_WIDE_BALLISTIC, "wide.toml").model.vehicle
    assert wide.alpha_max_deg == 20.0 and not has_lift(wide)
    # a table: no lift over α 0-10° (its lift starts beyond), lift over 0-15°
    table = _WIDE_BALLISTIC.replace(
        'preset = "ballistic"',
        'preset = "custom"\nmass_kg = 1000.0\n'
        "area_m2 = 1.0\naero_table = [[0.0, 0.0, 1.0], "
        "[10.0, 0.0, 1.2], [20.0, 0.3, 1.4]]",
    )
    assert not has_lift(
        parse(table.replace("alpha_max_deg = 20.0", "alpha_max_deg = 10.0"), "t.toml").model.vehicle
    )
    assert has_lift(
        parse(table.replace("alpha_max_deg = 20.0", "alpha_max_deg = 15.0"), "t.toml").model.vehicle
    )
    # the Newtonian delta has no lift only at α = 90°
    g = load("etkin-glider-earth").model.vehicle
    assert not has_lift(g.with_(alpha_min_deg=90.0, alpha_max_deg=90.0))
    assert has_lift(g.with_(alpha_min_deg=89.0, alpha_max_deg=90.0))


def test_footprint_of_a_body_without_lift_is_one_landing_point():
    from guidance_node.footprint import POINT_INSIDE_TOL_M
    from simnode.scenario import parse

    sc = parse(_WIDE_BALLISTIC, "wide.toml")
    pr = Predictor(sc)
    fp = footprint(pr)
    assert fp.shape == (1, 1) and not fp.has_lift
    assert list(fp.alphas_deg) == [sc.alpha_deg] and list(fp.banks_deg) == [0.0]
    assert fp.grid.valid[0] and fp.boundary == [] and fp.boundaries == []
    assert {e["limited_by"][0] for e in fp.edges.values()} == {"no_lift"}
    lat, lon = float(fp.grid.lat_deg[0]), float(fp.grid.lon_deg[0])
    assert (lat, lon) == (fp.current["landing_lat_deg"], fp.current["landing_lon_deg"])
    R = sc.model.planet.radius_m
    # inside: within POINT_INSIDE_TOL_M of the landing point; east along the equator
    step_deg = math.degrees(1.0 / R)
    assert footprint(pr, destination=(lat, lon)).destination_inside is True
    near = (lat, lon + 0.9 * POINT_INSIDE_TOL_M * step_deg)
    far = (lat, lon + 1.1 * POINT_INSIDE_TOL_M * step_deg)
    assert footprint(pr, destination=near).destination_inside is True
    assert footprint(pr, destination=far).destination_inside is False
    # the ballistic preset's one trim is over the load limit (Fig. 7, ~160 g): never inside
    bp = load("ballistic-plunge")
    fpb = footprint(Predictor(bp), destination=(0.0, 0.0))
    assert fpb.shape == (1, 1) and not fpb.grid.valid[0] and fpb.grid.over_load[0]
    assert fpb.destination_inside is False and fpb.edges == {} and fpb.boundary == []
    d = json.loads(guidance_cli.dumps(fpb.to_dict()))
    assert d["has_lift"] is False and d["boundary"] == [] and len(d["trims"]) == 1


def test_drag_body_footprint_flies_the_body_and_its_jettison_rule():
    """utia-transition: the glider towing a drag body, dropped at the match point by the
    kernel (P_JETTISON_MODE). The footprint's landing of the scenario's trim is where
    `reentry trajectory` (the sim at 0.01 s) lands it, within 50 m: the issue's bound for
    the 2 s guidance step (tests/validation/test_convergence.py; measured 0.2 m here).
    Flown without the body or without its jettison, the trim lands 2000-3200 km away."""
    from simnode.physics.layout import JETTISON_MATCH_POINT, K_T_JETTISON, P_JETTISON_MODE

    sc = load("utia-transition")
    pr = Predictor(sc)
    assert pr.p[P_JETTISON_MODE] == JETTISON_MATCH_POINT
    fp = footprint(pr)
    c = fp.current
    assert (c["alpha_deg"], c["bank_deg"]) == (sc.alpha_deg, sc.bank_deg) == (31.0, 0.0)
    s, _ = fly(sc)
    R = sc.model.planet.radius_m
    miss = great_circle_m(
        c["landing_lat_deg"], c["landing_lon_deg"], s["landing_lat_deg"], s["landing_lon_deg"], R
    )
    assert miss < 50.0
    assert c["outcome"] == s["outcome"] == "landed"
    assert c["t_end_s"] == pytest.approx(s["time_of_flight_s"], abs=0.5)
    assert c["peak_load_g"] == pytest.approx(s["peak_load_g"], rel=1e-3)
    # the body goes at the located match point, as in the sim (the predictor's own row)
    p = pr.predict(initial_state(sc), [(sc.alpha_deg, sc.bank_deg)], slew=False)
    assert p.K[0, K_T_JETTISON] == pytest.approx(s["jettison_t_s"], abs=0.1)
    # what the comparison tells apart: the same trim without the body, or keeping it
    v = sc.model.vehicle
    for veh in (
        v.with_(drag_body=None),
        v.with_(drag_body=dataclasses.replace(v.drag_body, jettison="command")),
    ):
        sc2 = dataclasses.replace(sc, model=sc.model.with_(vehicle=veh))
        c2 = footprint(Predictor(sc2), n_alpha=1, n_bank=1).current
        assert (
            great_circle_m(
                c2["landing_lat_deg"],
                c2["landing_lon_deg"],
                s["landing_lat_deg"],
                s["landing_lon_deg"],
                R,
            )
            > 1e6
        )


def test_footprint_json_is_strict_json(capsys):
    """The capsule's recommended trim carried a numpy bool (`converged`), which `json`
    refused; NaN and infinity are no JSON either."""
    ap = argparse.ArgumentParser()
    guidance_cli.add_args(ap)
    rc = guidance_cli.footprint_main(ap.parse_args(["lunar-return-capsule", "--json"]))
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert isinstance(d["recommended"]["converged"], bool)
    assert json.loads(
        guidance_cli.dumps(
            {
                "b": np.bool_(True),
                "i": np.int64(3),
                "a": np.array([1.5, np.nan]),
                "t": (math.inf, 2),
            }
        )
    ) == {"b": True, "i": 3, "a": [1.5, None], "t": [None, 2]}


@pytest.mark.parametrize("name", PRESETS)
def test_stop_near_skip_ends_only_the_trims_that_are_not_valid_either_way(name):
    """The edge bisections' early end: the valid trims fly bit for bit as without it;
    every near skip-out or skip-out ends as a skip-out, no later than it did; no valid
    trim is lost or gained."""
    sc = load(name)
    pr = Predictor(sc)
    v = sc.model.vehicle
    trims = np.array(
        [
            (a, b)
            for a in np.linspace(v.alpha_min_deg, v.alpha_max_deg, 9)
            for b in np.linspace(-v.bank_max_deg, v.bank_max_deg, 9)
        ]
    )
    st = initial_state(sc)
    full = pr.predict(st, trims)
    cut = pr.predict(st, trims, stop_near_skip=True)
    assert np.array_equal(full.valid, cut.valid)
    ok = full.valid
    assert np.array_equal(full.lat_deg[ok], cut.lat_deg[ok])
    assert np.array_equal(full.lon_deg[ok], cut.lon_deg[ok])
    assert np.array_equal(full.peak_load_g[ok], cut.peak_load_g[ok])
    ended = full.near_skip | full.skipped_out
    assert ended.any(), "no skip-out in the grid: the test would test nothing"
    assert np.all(cut.skipped_out[ended])
    assert np.all(cut.t_end_s[ended] <= full.t_end_s[ended])
    # the near skip-outs are where the time goes: they end sooner
    if full.near_skip.any():
        assert np.all(cut.t_end_s[full.near_skip] < full.t_end_s[full.near_skip])
