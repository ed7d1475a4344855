"""Convergence: the fixed-step RK4 against scipy's DOP853 at tight tolerance.

The issue's criterion: with the default step, landing point within 50 m and
peak load within 0.1 % of DOP853 (rtol 1e-11), on the glider and capsule
presets. We check the sim node's step (0.01 s) and the candidate guidance steps (1 s, 2 s).
The reference integrates the very same compiled right-hand side, with a
terminal event at the end-of-entry altitude.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from simnode.physics.dynamics import deriv, observe
from simnode.physics.frames import great_circle_m, to_flight
from simnode.physics.integrate import fly_rows
from simnode.physics.layout import (
    A_ALPHA,
    A_BANK,
    K_ATTACHED,
    K_OUTCOME,
    K_PEAK_LOAD,
    NO,
    O_LOAD,
    OUT_LANDED,
)
from simnode.scenario import load


def _reference(sc):
    m = sc.model
    p = m.params()
    x0, a, c, k = sc.initial()
    al, bk, att = a[A_ALPHA], a[A_BANK], float(k[K_ATTACHED])
    dx = np.empty(8)
    o = np.empty(NO)

    def rhs(t, x):
        deriv(x, al, bk, att, p, m.lnrho, m.aero, dx)
        return dx.copy()

    def end(t, x):
        return to_flight(x, m.planet.radius_m)[0] - m.end_alt_m

    end.terminal, end.direction = True, -1
    sol = solve_ivp(
        rhs,
        (0.0, 20_000.0),
        x0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-6,
        events=end,
        dense_output=True,
    )
    assert sol.status == 1
    t_end = sol.t_events[0][0]
    ts = np.linspace(0.0, t_end, 40_001)
    loads = []
    for xi in sol.sol(ts).T:
        observe(xi, al, bk, att, p, m.lnrho, m.aero, o)
        loads.append(o[O_LOAD])
    i = int(np.argmax(loads))
    # refine the sampled peak by the parabola through its neighbours
    y0, y1, y2 = loads[i - 1], loads[i], loads[i + 1]
    peak = y1 - 0.125 * (y0 - y2) ** 2 / (y0 - 2 * y1 + y2)
    alt, lat, lon, *_ = to_flight(sol.y_events[0][0], m.planet.radius_m)
    return math.degrees(lat), math.degrees(lon), peak


@pytest.mark.parametrize("preset", ["etkin-glider-earth", "lunar-return-capsule"])
@pytest.mark.parametrize("dt", [0.01, 1.0, 2.0])
def test_rk4_converges_to_dop853(preset, dt):
    sc = load(preset)
    lat, lon, peak = _reference(sc)
    X, A, K = fly_rows(sc.model, [sc.initial()], dt)
    assert K[0, K_OUTCOME] == OUT_LANDED
    alt, la, lo, *_ = to_flight(X[0], sc.model.planet.radius_m)
    miss = great_circle_m(lat, lon, math.degrees(la), math.degrees(lo), sc.model.planet.radius_m)
    print(f"{preset} dt={dt}: miss {miss:.3f} m, peak {K[0, K_PEAK_LOAD]:.5f} vs {peak:.5f} g")
    assert miss < 50.0
    assert K[0, K_PEAK_LOAD] == pytest.approx(peak, rel=1e-3)


@pytest.mark.parametrize("preset", ["etkin-glider-earth", "lunar-return-capsule"])
def test_guidance_step_over_a_whole_footprint_grid(preset):
    """The guidance predictor's step (GUIDANCE_DT_S = 2 s) over a Wingrove-Coate
    grid of 9 α × 13 σ trims, against the same trims at 0.05 s: every outcome
    the same, landing points within 50 m (measured ≤ 8.7 m, the capsule's
    steepest trims) and peak loads within 0.5 % (measured ≤ 0.38 %). At 4 s
    the capsule's loads are off by 0.9 %, which is why the step is 2 s."""
    from guidance_node.predictor import GUIDANCE_DT_S

    sc = load(preset)
    m, v = sc.model, sc.model.vehicle
    rows = [
        sc.initial(a, b)
        for a in np.linspace(v.alpha_min_deg, v.alpha_max_deg, 9)
        for b in np.linspace(-0.9 * v.bank_max_deg, 0.9 * v.bank_max_deg, 13)
    ]
    out = {}
    for dt in (0.05, GUIDANCE_DT_S):
        X, A, K = fly_rows(m, rows, dt)
        ll = np.degrees([to_flight(x, m.planet.radius_m)[1:3] for x in X])
        out[dt] = ll, K[:, K_PEAK_LOAD].copy(), K[:, K_OUTCOME].copy()
    (ll0, pk0, oc0), (ll1, pk1, oc1) = out[0.05], out[GUIDANCE_DT_S]
    assert np.array_equal(oc0, oc1)
    d = great_circle_m(ll0[:, 0], ll0[:, 1], ll1[:, 0], ll1[:, 1], m.planet.radius_m)
    assert d.max() < 50.0
    assert np.max(np.abs(pk1 / pk0 - 1.0)) < 5e-3


def test_utia_drag_body_goes_at_the_located_match_point_whatever_the_step():
    """The jettison at the match point (Figs. 23-27) happens at the located time inside
    the step, not at the next step. Before, the body was carried to the step's end:
    up to 2 s too long at the guidance step, which moved the landing by 15-35 km.
    Now, at every step, the jettison time is the match point's (to 1e-7 of a step, the
    event location's tolerance, plus the integration error: 1 ms allowed), and the
    landing at the guidance step is within the issue's 50 m of the one at 0.005 s
    (measured 0.18 m)."""
    import dataclasses

    from guidance_node.predictor import GUIDANCE_DT_S
    from simnode.sim.trajectory import fly

    sc = load("utia-transition")
    out = {}
    for dt in (0.005, 0.01, GUIDANCE_DT_S):
        s, _ = fly(dataclasses.replace(sc, dt_s=dt, substeps=1))
        t_match = next(e["t_s"] for e in s["events"] if e["event"] == "match_point")
        assert s["outcome"] == "landed"
        assert s["jettison_t_s"] == pytest.approx(t_match, abs=1e-9)
        out[dt] = s
    t_ref = out[0.005]["jettison_t_s"]
    for dt in (0.01, GUIDANCE_DT_S):
        assert out[dt]["jettison_t_s"] == pytest.approx(t_ref, abs=1e-3)
        miss = great_circle_m(
            out[dt]["landing_lat_deg"],
            out[dt]["landing_lon_deg"],
            out[0.005]["landing_lat_deg"],
            out[0.005]["landing_lon_deg"],
            sc.model.planet.radius_m,
        )
        print(
            f"utia dt={dt}: jettison {out[dt]['jettison_t_s'] - t_ref:+.2e} s, landing {miss:.2f} m"
        )
        assert miss < 50.0
