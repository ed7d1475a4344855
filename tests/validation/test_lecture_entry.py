"""The lecture's analytic results and published numbers (Figs. 6-9, 11, 13, 14).

Each test names its source and states its tolerance and why.
"""

import math

import numpy as np
import pytest

from simnode.physics import atmosphere as atm
from simnode.physics.constants import FT_M, G0_MPS2, MPH_MPS
from simnode.physics.integrate import fly_rows
from simnode.physics.layout import (
    K_DIP_ALT,
    K_DIP_FOUND,
    K_OUTCOME,
    K_PEAK_LOAD,
    OUT_LANDED,
    OUT_SKIPPED_OUT,
)
from simnode.physics.planets import PLANETS
from simnode.physics.vehicles import VEHICLES
from tests.conftest import flat_model, lecture_glider, lecture_model

V_CIRC_EARTH = 17_700 * MPH_MPS
V_CIRC_MARS = 8_000 * MPH_MPS
BALLISTIC = VEHICLES["ballistic"]


def allen_eggers_peak_g(planet, v_e, gamma_deg):
    """Fig. 6: a_max = β V_E² sin|γ| / (2e), in Earth g."""
    h = atm.preset(planet, "etkin1961").scale_height_m
    return v_e**2 * math.sin(math.radians(abs(gamma_deg))) / (2 * math.e * h) / G0_MPS2


def fly_one(model, v, fpa, alpha=0.0, bank=0.0, dt=0.01, alt=None):
    row = model.initial(model.ei_alt_m if alt is None else alt, 0, 0, v, fpa, 90.0, alpha, bank)
    X, A, K = fly_rows(model, [row], dt)
    return X[0], K[0]


@pytest.mark.parametrize("gamma", [90.0, 45.0, 10.0, 3.0])
def test_allen_eggers_peak_deceleration_flat_no_gravity(gamma):
    """Constant γ, no gravity (Fig. 6): the numerical peak matches β V² sinγ / 2e.

    Tolerance 0.05 %: the solution is exact for these equations; what is left
    is the RK4 error at 0.01 s, the parabolic peak interpolation, and the
    start at 400,000 ft instead of infinity (a factor exp(-βy_E) ≈ 5e-8)."""
    m = flat_model(vehicle=BALLISTIC, end_alt_m=0.0, end_speed_mps=100.0)
    _, k = fly_one(m, V_CIRC_EARTH, -gamma)
    expect = allen_eggers_peak_g("earth", V_CIRC_EARTH, gamma)
    assert k[K_PEAK_LOAD] == pytest.approx(expect, rel=5e-4)


def test_lecture_fig7_earth_vertical_160g():
    """Fig. 7: 'a vertical plunge ... gives a deceleration of almost 160 g'.

    Analytic with the lecture's β and circular speed: 160.5 g (±2 %: the
    figure is read off a plot). The full equations (curved planet, gravity)
    give more, because gravity keeps accelerating a vertical plunge: we
    assert that difference is positive and under 6 % (measured: +4.0 %)."""
    ae = allen_eggers_peak_g("earth", V_CIRC_EARTH, 90.0)
    assert ae == pytest.approx(160.0, rel=0.02)
    m = lecture_model(vehicle=BALLISTIC, end_alt_m=0.0, end_speed_mps=100.0)
    _, k = fly_one(m, V_CIRC_EARTH, -90.0)
    assert 0.0 < k[K_PEAK_LOAD] / ae - 1.0 < 0.06


def _angle_for_peak(model, v, target_g, lo, hi):
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        _, k = fly_one(model, v, -mid, dt=0.05)
        if k[K_PEAK_LOAD] > target_g:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def test_lecture_fig7_earth_10g_near_4_to_5_deg():
    """Fig. 7: to stay under 10 g 'on the basis of this calculation' the entry
    angle for Earth must be 'of the order of 4-5°'.

    The calculation (Allen-Eggers) puts it at 3.57° (±0.05°, the lecture's
    own β and speed); 'of the order of 4-5°' is a reading of the figure. The
    full equations give a smaller angle still (measured 2.9°): on a shallow
    ballistic path gravity steepens γ before the peak, so the peak is higher
    than the constant-γ estimate. We assert 2.5° to 3.57°."""
    ae = math.degrees(math.asin(10.0 / allen_eggers_peak_g("earth", V_CIRC_EARTH, 90.0)))
    assert ae == pytest.approx(3.57, abs=0.05)
    m = lecture_model(vehicle=BALLISTIC, end_alt_m=0.0, end_speed_mps=100.0)
    full = _angle_for_peak(m, V_CIRC_EARTH, 10.0, 1.0, 20.0)
    assert 2.5 < full < ae


def test_lecture_fig7_mars_10g_near_50_deg():
    """Fig. 7: on Mars 'accelerations of the order of 10 g would not be exceeded
    until entry angles of the order of 50°'. Analytic (1961 β, 8,000 mph):
    48.6°. The full equations on the 1961 Mars give less (measured 42.7°):
    as on Earth, gravity steepens the path before the peak, and on Mars it
    has longer to act (lower speed, a deeper atmosphere). We assert 40° to
    the analytic angle."""
    v = V_CIRC_MARS
    ae = math.degrees(math.asin(10.0 / allen_eggers_peak_g("mars", v, 90.0)))
    assert 45.0 < ae < 55.0
    m = lecture_model("mars", vehicle=BALLISTIC, end_alt_m=0.0, end_speed_mps=50.0)
    full = _angle_for_peak(m, v, 10.0, 20.0, 89.0)
    assert 40.0 < full < ae


def _fig9(planet, gamma_deg=3.0):
    a = atm.preset(planet, "etkin1961")
    m = flat_model(planet)
    x, k = fly_one(m, 7900.0, -gamma_deg, alpha=63.0)
    assert k[K_DIP_FOUND] == 1.0
    beta = 1.0 / a.scale_height_m
    cl_s_m = (
        2
        * math.sin(math.radians(63)) ** 2
        * math.cos(math.radians(63))
        * m.vehicle.area_m2
        / m.vehicle.mass_kg
    )
    g = math.radians(gamma_deg)
    lecture = math.log(cl_s_m * a.rho0_kgpm3 / (beta * g**2)) / beta
    # exact for these equations (no small-angle step, finite start altitude)
    exact = (
        -math.log(
            2 * beta * (1 - math.cos(g)) / (cl_s_m * a.rho0_kgpm3) + math.exp(-beta * m.ei_alt_m)
        )
        / beta
    )
    return k[K_DIP_ALT], lecture, exact


def test_lecture_fig9_minimum_height_earth():
    """Fig. 9: y_min = (1/β) ln(CL S ρ0 / (m β γ²)); 3°, CL S/m = 1: 237,000 ft.

    Numerical vs the exact integral of the same equations: 1 m (locating the
    dip to 1e-7 of a step). vs the lecture's small-angle formula: 20 m (the
    γ²/2 ≈ 1 − cos γ step). vs the printed 237,000 ft: 0.3 % (printed to 3 figures,
    and 23,900 ft is our reading of the scale height)."""
    y, lecture, exact = _fig9("earth")
    assert y == pytest.approx(exact, abs=1.0)
    assert y == pytest.approx(lecture, abs=20.0)
    assert y / FT_M == pytest.approx(237_000, rel=3e-3)


def test_lecture_fig9_minimum_height_mars():
    """Fig. 9: 508,000 ft on Mars. The 1961 Mars ρ0 is fitted to this very
    number (atmosphere.py), so this checks the pipeline, not the fit: same
    tolerances as for Earth."""
    y, lecture, exact = _fig9("mars")
    assert y == pytest.approx(exact, abs=1.0)
    assert y / FT_M == pytest.approx(508_000, rel=3e-3)


@pytest.mark.parametrize("alpha", [63.0, 43.7, 31.0])
def test_lecture_fig9_speed_at_first_bottom(alpha):
    """Fig. 9: V_b = V_E exp(−γ_E / (L/D)), exact in the flat no-gravity limit
    (dV/dγ = V D/L): 1e-5 relative (RK4 + event location)."""
    from simnode.physics.integrate import SCRATCH_SHAPE, W_OS, advance
    from simnode.physics.layout import K_NEV, O_SPEED

    m = flat_model()
    x, a, c, k = m.initial(m.ei_alt_m, 0, 0, 7900.0, -3.0, 90.0, alpha, 0.0)
    p = m.params()
    ev = np.zeros((8, 3))
    w = np.empty(SCRATCH_SHAPE)
    # step until the first-dip event, then read the located state
    while k[K_DIP_FOUND] == 0:
        k[K_NEV] = 0
        advance(x, a, c, k, p, m.lnrho, m.aero, 0.01, 1, ev, w)
    cl = 2 * math.sin(math.radians(alpha)) ** 2 * math.cos(math.radians(alpha))
    cd = 0.03 + 2 * math.sin(math.radians(alpha)) ** 3
    v_b = w[W_OS][O_SPEED]  # the observables at the located dip
    assert v_b == pytest.approx(7900.0 * math.exp(-math.radians(3.0) / (cl / cd)), rel=1e-5)


def test_lecture_fig14_wing_loading_is_an_altitude_scale():
    """Fig. 14: a factor 10 in CL S/m shifts the path up by about 50,000 ft,
    speed, load and γ unchanged at corresponding points.

    Exact shift for an exponential atmosphere on a flat planet: ln(10)/β =
    55,000 ft. On the lecture's full equations we assert the shift at equal
    speed within 3 % of that and the load factor within 6 % (measured: shift
    54,500-55,800 ft, loads within 3.3 %): across the shift g and V²/r change
    by 0.5 % and 0.26 %, and near circular speed their small difference
    g − V²/r changes by a few per cent. The apex of the skip (V ≈ 0.8 Vc
    here) is left out: there the load is small and a steep function of phase."""
    res = []
    for w in (1.0, 10.0):
        m = lecture_model(vehicle=lecture_glider(w))
        row = m.initial(m.ei_alt_m, 0, 0, V_CIRC_EARTH, -3.0, 90.0, 63.0, 0.0)
        hist = _history(m, row, dt=0.1)
        res.append(hist)
    shift_expect = math.log(10.0) * atm.EARTH_1961_SCALE_HEIGHT_M
    for frac in (0.95, 0.7, 0.5, 0.3):
        (h1, n1), (h10, n10) = (_at_speed(hh, frac * V_CIRC_EARTH) for hh in res)
        assert h10 - h1 == pytest.approx(shift_expect, rel=0.03)
        assert n10 == pytest.approx(n1, rel=0.06)


def _history(model, row, dt):
    """(t, alt, speed, load) every step, through the kernel one step at a time."""
    from simnode.physics.integrate import SCRATCH_SHAPE, W_O1, advance
    from simnode.physics.layout import K_NEV, K_OUTCOME, O_ALT, O_LOAD, O_SPEED, OUT_FLYING

    x, a, c, k = (np.array(v, float) for v in row)
    p = model.params()
    ev = np.zeros((8, 3))
    w = np.empty(SCRATCH_SHAPE)
    out = []
    while k[K_OUTCOME] == OUT_FLYING:
        k[K_NEV] = 0
        advance(x, a, c, k, p, model.lnrho, model.aero, dt, 1, ev, w)
        o = w[W_O1]  # the observables at the step's end
        out.append((o[O_ALT], o[O_SPEED], o[O_LOAD]))
    return np.array(out)


def _at_speed(hist, v):
    i = int(np.argmax(hist[:, 1] <= v))
    f = (hist[i - 1, 1] - v) / (hist[i - 1, 1] - hist[i, 1])
    return (
        hist[i - 1, 0] + f * (hist[i, 0] - hist[i - 1, 0]),
        hist[i - 1, 2] + f * (hist[i, 2] - hist[i - 1, 2]),
    )


def test_lecture_fig11_skip_out_at_26000_mph():
    """Fig. 11 (L/D 1/2, CL S/m 1, 3°): 'the tendency to skip out of the
    atmosphere at the highest speeds (26,000 mph) and to follow a wavy path
    at the lowest (10,000 mph)'. Outcomes are exact categories: 26,000 mph
    skips out, 18,000 mph stays in and lands; at 10,000 mph the path is wavy
    (its altitude rate changes sign more than once)."""
    m = lecture_model()
    outcomes = {}
    for mph in (26_000, 18_000, 10_000):
        _, k = fly_one(m, mph * MPH_MPS, -3.0, alpha=63.0, dt=0.05)
        outcomes[mph] = int(k[K_OUTCOME])
    assert outcomes[26_000] == OUT_SKIPPED_OUT
    assert outcomes[18_000] == OUT_LANDED
    assert outcomes[10_000] == OUT_LANDED
    row = m.initial(m.ei_alt_m, 0, 0, 10_000 * MPH_MPS, -3.0, 90.0, 63.0, 0.0)
    h = _history(m, row, dt=0.1)[:, 0]
    turns = np.sum(np.diff(np.sign(np.diff(h))) != 0)
    assert turns >= 2


def test_lecture_fig8_relative_beta_v2():
    """Fig. 8: βV² relative to Earth at circular speed: Venus 0.99, Earth 1.00,
    Mars 0.083, Jupiter 11.4; at escape speed twice that.

    From the lecture's own β ratios and Fig. 1 speeds; 5 %: the printed table
    itself is rounded (0.392 × (8,000/17,700)² = 0.080 against its 0.083)."""
    table_c = {"venus": 0.99, "earth": 1.00, "mars": 0.083, "jupiter": 11.4}
    table_e = {"venus": 1.98, "earth": 2.00, "mars": 0.166, "jupiter": 22.8}
    bE = 1.0 / atm.preset("earth", "etkin1961").scale_height_m
    vE = PLANETS["earth"].lecture_circular_mph
    for name, pl in PLANETS.items():
        b = 1.0 / atm.preset(name, "etkin1961").scale_height_m
        assert b * pl.lecture_circular_mph**2 / (bE * vE**2) == pytest.approx(
            table_c[name], rel=0.05
        )
        assert b * pl.lecture_escape_mph**2 / (bE * vE**2) == pytest.approx(table_e[name], rel=0.05)


def test_lecture_fig1_circular_and_escape_speeds():
    """Fig. 1: the planets' radius and μ reproduce its circular and escape speeds
    (mph) within 1.5 % (the table rounds; Jupiter's 'surface' is a choice)."""
    for pl in PLANETS.values():
        assert pl.circular_speed_mps() / MPH_MPS == pytest.approx(
            pl.lecture_circular_mph, rel=0.015
        )
        assert pl.escape_speed_mps() / MPH_MPS == pytest.approx(pl.lecture_escape_mph, rel=0.015)
