"""The 3-DOF dynamics against Vinh's spherical equations; poles, vertical
flight, the attitude actuator, event location, determinism, a step that goes
non-finite."""

import math

import numpy as np
import pytest

from guidance_node.predictor import GUIDANCE_DT_S
from simnode.physics import atmosphere as atm
from simnode.physics.dynamics import derivatives, forces, vinh_rates
from simnode.physics.frames import from_flight, to_flight
from simnode.physics.integrate import (
    SCRATCH_SHAPE,
    advance,
    fly_rows,
    propagate_batch,
)
from simnode.physics.layout import (
    C_BANK,
    EV_END_OF_ENTRY,
    EV_LOAD_LIMIT_END,
    EV_LOAD_LIMIT_START,
    K_BAD_VAR,
    K_LOAD_OVER_S,
    K_NEV,
    K_OUTCOME,
    K_PEAK_LOAD,
    K_STEP,
    K_T,
    OUT_LANDED,
    OUTCOME_NAMES,
    P_DENS_FACTOR,
    X_Q,
    X_RX,
)
from simnode.physics.model import Model
from simnode.physics.planets import PLANETS
from simnode.physics.vehicles import VEHICLES
from simnode.scenario import load
from simnode.sim.simulation import Simulation


def _model(rotating=True, vehicle="etkin-glider", **kw):
    return Model(PLANETS["earth"], atm.us1976(), VEHICLES[vehicle], rotating=rotating, **kw)


@pytest.mark.parametrize(
    "lat,hdg,bank", [(40.0, 30.0, 35.0), (-62.0, 250.0, -70.0), (5.0, 90.0, 0.0)]
)
def test_cartesian_derivative_equals_vinh_equations(lat, hdg, bank):
    """The planet-fixed Cartesian form is Vinh's system: the rates of
    (r, θ, φ, V, γ, ψ) from a central difference of the Cartesian flow agree
    with Vinh's right-hand sides to 1e-7 relative (difference step 1e-3 s:
    truncation ~1e-10, rounding ~1e-9)."""
    m = _model()
    p = m.params()
    x = np.zeros(8)
    x[:6] = from_flight(60_000.0, lat, 20.0, 6500.0, -1.5, hdg, m.planet.radius_m)
    x[7] = 300.0
    u = np.array([[math.radians(40.0), math.radians(bank), 0.0]])
    dx = derivatives(x, u, p, m.lnrho, m.aero)[0]
    eps = 1e-3

    def flight(xx):
        alt, la, lo, v, g, h = to_flight(xx, m.planet.radius_m)
        return np.array([alt, lo, la, v, g, h])

    num = (flight(x + eps * dx) - flight(x - eps * dx)) / (2 * eps)
    *_, l_m, d_m = forces(x, u[0, 0], u[0, 1], 0.0, p, m.lnrho, m.aero)
    alt, la, lo, v, g, h = to_flight(x, m.planet.radius_m)
    ref = np.array(
        vinh_rates(
            alt + m.planet.radius_m,
            lo,
            la,
            v,
            g,
            h,
            l_m,
            d_m,
            u[0, 1],
            m.planet.mu_m3ps2,
            m.planet.omega_radps,
        )
    )
    floor = np.array([1e-6, 1e-13, 1e-13, 1e-9, 1e-13, 1e-13])  # m/s, rad/s, m/s²
    assert np.all(np.abs(num - ref) <= 1e-7 * np.abs(ref) + floor), (num, ref)


def test_flight_over_the_pole_is_the_same_as_over_the_equator():
    """A non-rotating spherical planet has no preferred direction: a glider
    flown due north over the pole has the same altitude, speed and load
    history as one flown due east along the equator (1e-7 relative; Vinh's
    form would divide by cos φ = 0 here)."""
    m = _model(rotating=False)
    rows = [
        m.initial(m.ei_alt_m, 70.0, 10.0, 7800.0, -2.0, 0.0, 50.0, 0.0),
        m.initial(m.ei_alt_m, 0.0, 0.0, 7800.0, -2.0, 90.0, 50.0, 0.0),
    ]
    X, A, K = fly_rows(m, rows, 0.05)
    assert K[0, K_OUTCOME] == K[1, K_OUTCOME] == OUT_LANDED
    assert K[0, K_T] == pytest.approx(K[1, K_T], rel=1e-7)
    assert K[0, K_PEAK_LOAD] == pytest.approx(K[1, K_PEAK_LOAD], rel=1e-7)
    f0, f1 = to_flight(X[0], m.planet.radius_m), to_flight(X[1], m.planet.radius_m)
    assert f0[3] == pytest.approx(f1[3], rel=1e-7)
    # the polar one went over the top: it comes down heading south
    assert abs(math.degrees(f0[5]) - 180.0) < 1e-3


def test_vertical_plunge_with_lift_is_finite():
    """γ = −90°: no vertical plane to bank in; the lift reference falls back to
    north and nothing becomes NaN (a glider at α 45° dropped straight down)."""
    m = _model(rotating=True)
    X, A, K = fly_rows(m, [m.initial(m.ei_alt_m, 89.99, 0.0, 3000.0, -90.0, 0.0, 45.0, 30.0)], 0.01)
    assert np.all(np.isfinite(X)) and K[0, K_OUTCOME] == OUT_LANDED


def test_bank_actuator_limits_rate_and_acceleration():
    """A 0 → 60° bank command with 20°/s and 10°/s²: the time-optimal move takes
    5 s (2 s accelerating, 1 s at 20°/s, 2 s braking), never exceeds the rate
    limit nor the acceleration limit before the last step, and stops on 60°
    without overshoot. The last step lands the axis on the target at rest:
    the rate it drops there is under 2°/s (a tenth of the rate limit), as a
    real rate loop settles inside its deadband."""
    from simnode.physics.integrate import _track

    sc = load("lunar-return-capsule")
    sim = Simulation(sc)
    sim.reset(bank_deg=0.0)
    sim.command(bank_deg=60.0)
    banks = [0.0]
    while sim.t_s < 8.0:
        sim.tick()
        banks.append(sim.observe()["bank_deg"])
    b = np.array(banks)
    dt = 1.0 / sc.rate_hz
    assert (np.diff(b) / dt).max() <= 20.0 + 1e-9
    assert b.max() <= 60.0 + 1e-12
    assert np.argmax(b >= 60.0 - 1e-9) * dt == pytest.approx(5.0, abs=0.2)
    # the actuator's own rate, step by step (the sim's physics step)
    a, v, h = math.radians(10.0), math.radians(20.0), sc.dt_s
    pos, rate, rates = 0.0, 0.0, [0.0]
    for _ in range(int(8.0 / h)):
        pos, rate = _track(pos, rate, math.radians(60.0), v, a, h)
        rates.append(rate)
    r = np.degrees(rates)
    jumps = np.abs(np.diff(r)) / h
    arrive = int(np.argmax(r[1:] == 0.0))  # the step that lands on the target
    assert jumps[:arrive].max() <= 10.0 * (1 + 1e-9)
    assert r[arrive] < 2.0


def test_events_are_located_inside_the_step():
    """End of entry lands on the end speed (1 mm/s) with a 0.5 s step; the load
    limit crossings of a plunge found with a 0.5 s step agree with a 0.005 s
    run to 0.02 s (event location is on the RK4 sub-step, not the grid)."""
    m = _model(
        rotating=False, vehicle="ballistic", load_limit_g=10.0, end_alt_m=0.0, end_speed_mps=300.0
    )
    row = m.initial(m.ei_alt_m, 0, 0, 7800.0, -30.0, 90.0, 0.0, 0.0)
    res = {}
    for dt in (0.5, 0.005):
        x, a, c, k = (np.array(v) for v in row)
        ev = np.zeros((32, 3))
        w = np.empty(SCRATCH_SHAPE)
        advance(x, a, c, k, m.params(), m.lnrho, m.aero, dt, 10**7, ev, w)
        n = int(k[K_NEV])
        res[dt] = {int(code): t for code, t, _ in ev[:n]}
        res[dt]["over"] = k[K_LOAD_OVER_S]
        assert to_flight(x, m.planet.radius_m)[3] == pytest.approx(m.end_speed_mps, abs=1e-3)
    for code in (EV_LOAD_LIMIT_START, EV_LOAD_LIMIT_END, EV_END_OF_ENTRY):
        assert res[0.5][code] == pytest.approx(res[0.005][code], abs=0.02)
    assert res[0.5]["over"] == pytest.approx(res[0.005]["over"], abs=0.02)


def test_heat_load_is_the_integral_of_the_heat_rate():
    """Q = ∫q dt: the integrated state against the trapezoid sum of the
    per-tick heat rates of the same run (0.2 %: the trapezoid's own error)."""
    sim = Simulation(load("etkin-glider-earth"))
    t, q = [0.0], [sim.observe()["heat_rate_wpm2"]]
    while not sim.done:
        sim.tick()
        o = sim.observe()
        t.append(o["t_s"])
        q.append(o["heat_rate_wpm2"])
    assert sim.x[X_Q] == pytest.approx(np.trapezoid(q, t), rel=2e-3)


def test_same_inputs_same_trajectory_bit_for_bit():
    """Determinism: two runs of the same scenario and inputs are identical."""
    a = Simulation(load("etkin-glider-earth"))
    b = Simulation(load("etkin-glider-earth"))
    for s in (a, b):
        for i in range(3000):
            if i == 500:
                s.command(bank_deg=30.0)
            s.tick()
    assert np.array_equal(a.x, b.x) and np.array_equal(a.k, b.k)


def test_one_step_calls_equal_one_long_call_bit_for_bit():
    """`advance` keeps the last step's force terms in its scratch across calls (the sim
    node calls it once a tick). N calls of one step equal one call of N steps to the
    bit, through an attitude change; and a change of p, or of x, between calls is not
    served the stale terms: it gives what a fresh scratch gives."""
    sc = load("etkin-glider-earth")
    m = sc.model
    p = m.params()

    def run(chunks, poke=None, turn=True):
        x, a, c, k = sc.initial()
        ev, w = np.zeros((64, 3)), np.full(SCRATCH_SHAPE, np.nan)
        pp = p.copy()
        done = 0
        for i, n in enumerate(chunks):
            if turn and done >= 3000:
                c[C_BANK] = math.radians(40.0)  # the actuator moves: terms recomputed
            if poke is not None:
                poke(i, x, pp, w)
            k[K_NEV] = 0.0
            done += advance(x, a, c, k, pp, m.lnrho, m.aero, 0.01, n, ev, w)
        return x, k

    x1, k1 = run([3000, 3000])
    xn, kn = run([3000] + [1] * 3000)
    assert np.array_equal(x1, xn) and np.array_equal(k1, kn)

    def dens(i, x, pp, w):  # the density factor changes before call 2
        if i == 2:
            pp[P_DENS_FACTOR] = 1.1

    def fresh(i, x, pp, w):  # ... or the cache is wiped: the reference
        if i == 2:
            pp[P_DENS_FACTOR] = 1.1
        w[:] = np.nan

    # (the attitude held, so that the terms would be reused)
    assert not np.array_equal(run([3000, 1, 2000], dens, False)[0], run([5001], None, False)[0])
    assert np.array_equal(
        run([3000, 1, 2000], dens, False)[0], run([3000, 1, 2000], fresh, False)[0]
    )

    def nudge(i, x, pp, w):  # the state is moved between calls
        if i == 2:
            x[0] += 1.0

    def nudge_fresh(i, x, pp, w):
        nudge(i, x, pp, w)
        if i == 2:
            w[:] = np.nan

    assert np.array_equal(
        run([3000, 1, 2000], nudge, False)[0], run([3000, 1, 2000], nudge_fresh, False)[0]
    )


def test_gravity_modes():
    """inverse_square: μ/r²; constant: μ/R² at every height; none: 0 (vacuum, 100 km up)."""
    from simnode.physics.atmosphere import VACUUM

    for mode, expect in (
        ("inverse_square", lambda r, R, mu: mu / r**2),
        ("constant", lambda r, R, mu: mu / R**2),
        ("none", lambda r, R, mu: 0.0),
    ):
        m = Model(PLANETS["earth"], VACUUM, VEHICLES["ballistic"], rotating=False, gravity=mode)
        x = np.zeros(8)
        x[:6] = from_flight(100_000.0, 10.0, 20.0, 0.0, 0.0, 0.0, m.planet.radius_m)
        dx = derivatives(x, [[0.0, 0.0, 0.0]], m.params(), m.lnrho, m.aero)[0]
        R, mu = m.planet.radius_m, m.planet.mu_m3ps2
        assert np.linalg.norm(dx[3:6]) == pytest.approx(expect(R + 100_000.0, R, mu), rel=1e-12)


def test_wind_acts_through_the_air_relative_velocity():
    """A 50 m/s headwind shortens a glide and a tailwind lengthens it; with
    no wind the dispersion fields change nothing."""
    ranges = {}
    for label, speed, frm in (("head", 50.0, 90.0), ("tail", 50.0, 270.0), ("calm", 0.0, 0.0)):
        m = _model(rotating=False, wind_mps=speed, wind_from_deg=frm)
        X, A, K = fly_rows(m, [m.initial(m.ei_alt_m, 0, 0, 7800.0, -2.0, 90.0, 40.0, 0.0)], 0.1)
        ranges[label] = math.degrees(to_flight(X[0], m.planet.radius_m)[2])
    assert ranges["head"] < ranges["calm"] < ranges["tail"]


def test_a_non_finite_step_ends_that_row_at_its_last_finite_state():
    """propagate_batch (the predictor's kernel): a row whose step goes non-finite (here
    an air 1e308 times as dense: the drag overflows to inf on the first step) ends at
    once with outcome numerical_error, the variable named, its state the last finite one
    (the start); the other rows of the batch fly on as if alone."""
    sc = load("etkin-glider-earth")
    m = sc.model
    rows = [sc.initial() for _ in range(3)]
    X, A, C, K = (np.array([r[i] for r in rows]) for i in range(4))
    P = np.tile(m.params(), (3, 1))
    P[1, P_DENS_FACTOR] = 1e308
    steps = propagate_batch(X, A, C, K, P, m.lnrho, m.aero, GUIDANCE_DT_S, 10_000)
    assert OUTCOME_NAMES[int(K[1, K_OUTCOME])] == "numerical_error"
    assert steps[1] == 0 and K[1, K_T] == 0.0 and K[1, K_STEP] == 0.0
    assert np.array_equal(X[1], rows[1][0]) and np.all(np.isfinite(X[1]))
    assert K[1, K_BAD_VAR] == X_RX  # the position takes the velocity's inf first
    Xa, _, Ka = fly_rows(m, [sc.initial()], GUIDANCE_DT_S)
    for i in (0, 2):
        assert K[i, K_OUTCOME] == OUT_LANDED and K[i, K_BAD_VAR] == -1.0
        assert np.array_equal(X[i], Xa[0]) and np.array_equal(K[i], Ka[0])


def _heat_sink_of_a_gram(tmp_path):
    """A capsule whose heat sink is 1e-9 of its mass (5.6 mg): it passes validation,
    and its temperature rate (mean heat over its area / its capacity) is so large
    that the fixed step cannot hold it: RK4 overflows in the second step."""
    f = tmp_path / "thin-heat-sink.toml"
    f.write_text(
        '[vehicle]\npreset = "capsule"\nheatsink_mass_fraction = 1e-9\n'
        "[entry]\nspeed_mps = 11000.0\nfpa_deg = -6.5\n"
    )
    return f


def test_a_non_finite_state_ends_the_simulation_with_numerical_error(tmp_path):
    """Simulation.tick: the flight ends in the step that goes non-finite, with the step
    and the variable in the summary and a numerical_error event; the state kept is the
    last finite one, so that observe() and the sim/state message (the wire contract
    refuses NaN) stay finite."""
    sim = Simulation(load(_heat_sink_of_a_gram(tmp_path)))
    ticks = 0
    while not sim.done and ticks < 1000:
        sim.tick()
        ticks += 1
    s = sim.summary()
    assert s["outcome"] == "numerical_error" and ticks == 1
    assert s["numerical_error"] == {"step": 2, "t_s": 0.01, "variable": "x[7] (heatsink_temp_k)"}
    assert s["events"][-1] == {"event": "numerical_error", "t_s": 0.01, "value": 7.0}
    assert s["steps"] == 1 and s["time_of_flight_s"] == 0.01
    st = sim.observe()
    assert all(math.isfinite(v) for v in st.values() if isinstance(v, float))
    assert sim.state_message().heatsink_temp_k == st["heatsink_temp_k"]
    assert Simulation(load("etkin-glider-earth")).summary()["numerical_error"] is None


def test_a_flight_that_starts_over_the_load_limit_opens_the_interval_at_the_start(tmp_path):
    """Started at 30 km and 7 km/s the ballistic body is over 10 g at t = 0: the
    load-limit interval opens at t = 0 and closes where the load falls through the
    limit, once (not opened by that fall and left open to the end of the flight)."""
    f = tmp_path / "low.toml"
    f.write_text(
        '[planet]\nname = "earth"\natmosphere = "us1976"\nrotating = false\n'
        '[vehicle]\npreset = "ballistic"\n'
        "[entry]\naltitude_m = 30000.0\nspeed_mps = 7000.0\nfpa_deg = -20.0\n"
        "[end]\naltitude_m = 0.0\nspeed_mps = 300.0\n"
    )
    sim = Simulation(load(f))
    assert sim.observe()["load_g"] > 10.0
    while not sim.done:
        sim.tick()
    s = sim.summary()
    lim = [e for e in s["events"] if e["event"].startswith("load_limit")]
    assert [e["event"] for e in lim] == ["load_limit_start", "load_limit_end"]
    assert lim[0]["t_s"] == 0.0 and 10.0 < lim[1]["t_s"] < s["time_of_flight_s"] - 5.0
    assert s["limits_exceeded"]["load_g"]["duration_s"] == pytest.approx(lim[1]["t_s"], abs=1e-12)
    assert s["peak_load_g"] > 10.0


def test_a_finite_state_whose_altitude_overflows_is_a_numerical_error():
    """A position of 1e160 m is finite, but its radius (√ of 1e320) is not: the
    altitude every event reads is inf. That ends the row too, naming the variable
    that overflowed (the largest of position and velocity: rx)."""
    sc = load("etkin-glider-earth")
    m = sc.model
    x, a, c, k = sc.initial()
    x[0] = 1e160
    X, A, C, K = (np.array([v]) for v in (x, a, c, k))
    propagate_batch(X, A, C, K, np.array([m.params()]), m.lnrho, m.aero, GUIDANCE_DT_S, 1000)
    assert OUTCOME_NAMES[int(K[0, K_OUTCOME])] == "numerical_error"
    assert K[0, K_BAD_VAR] == X_RX and K[0, K_STEP] == 0.0 and X[0, 0] == 1e160
