"""Figs. 9 and 11-15: lifting entry flight paths, altitude against distance flown.

Fig. 9 is the flat, no-gravity approximation (minimum height, speed at the first
bottom); Figs. 11-15 are the lecture's analogue-computer solutions of the complete
equations: the glider of Fig. 13 (L/D 1/2 at α 63°, CL S/m = 1 ft²/slug) entering at
3° below the horizon, one parameter changed per figure.
"""

from __future__ import annotations

import math

import numpy as np

from reentry.figures.figure import Curve, Figure, Mark, Panel, between, curve_only, within
from reentry.figures.models import (
    V_CIRC_EARTH_MPS,
    V_CIRC_MARS_MPS,
    at_speed,
    flat_model,
    fly_one,
    glider_at_wing_loading,
    glider_cd,
    glider_cl,
    history,
    lecture_glider,
    lecture_model,
    scale_height_m,
)
from simnode.physics import atmosphere as atm
from simnode.physics.constants import FT_M, MILE_M, MPH_MPS
from simnode.physics.layout import K_DIP_ALT, K_DIP_FOUND, OUT_LANDED, OUT_SKIPPED_OUT

X_MI, Y_KFT = "distance flown (miles)", "altitude (thousands of ft)"
FIG9_SPEED_MPS = 7900.0
FIG9_FPA_DEG = 3.0
FIG11_MPH = (10_000, 14_000, 18_000, 26_000)
FIG12_ANGLES_DEG = (2.0, 4.0, 6.0, 8.0)
# Fig. 13's table: α, and its L/D and CL as printed
FIG13_TABLE = (
    (90.0, 0.00, 0.00),
    (63.0, 0.50, 0.72),
    (43.7, 1.00, 0.69),
    (31.0, 1.50, 0.45),
    (20.0, 2.00, 0.22),
)
FIG13_WING_LOADING_PSF = 22.7


def _path(label, h, dashed=False) -> Curve:
    return Curve.of(label, h.range_m / MILE_M, h.alt_m / FT_M / 1e3, dashed)


def _turns(h) -> int:
    """How often the altitude rate changes sign: a wavy path turns more than once."""
    return int(np.sum(np.diff(np.sign(np.diff(h.alt_m))) != 0))


def fig9_minimum_height(planet: str) -> tuple[float, float, float]:
    """(simulated, lecture's formula, exact) minimum height (m) of the flat no-gravity
    lifting path at 3°, CL S/m = 1, α 63°, 7,900 m/s.

    Lecture: y_min = (1/β) ln(CL S ρ0 / (m β γ²)); exact for these equations:
    y_min = −(1/β) ln(2β(1 − cos γ)/(CL S ρ0/m) + exp(−β y_E))."""
    a = atm.preset(planet, "etkin1961")
    m = flat_model(planet)
    _, k = fly_one(m, FIG9_SPEED_MPS, -FIG9_FPA_DEG, alpha_deg=63.0)
    assert k[K_DIP_FOUND] == 1.0
    beta = 1.0 / a.scale_height_m
    cl_s_m = glider_cl(63.0) * m.vehicle.area_m2 / m.vehicle.mass_kg
    g = math.radians(FIG9_FPA_DEG)
    lecture = math.log(cl_s_m * a.rho0_kgpm3 / (beta * g**2)) / beta
    exact = (
        -math.log(
            2 * beta * (1 - math.cos(g)) / (cl_s_m * a.rho0_kgpm3) + math.exp(-beta * m.ei_alt_m)
        )
        / beta
    )
    return float(k[K_DIP_ALT]), lecture, exact


def fig9() -> Figure:
    rows, curves = [], []
    for planet, printed_ft in (("earth", 237_000), ("mars", 508_000)):
        y, lecture, exact = fig9_minimum_height(planet)
        name = planet.title()
        rows.append(
            within(
                f"{name}: minimum height, against the exact integral",
                "",
                y,
                "m",
                exact,
                abs_=1.0,
                note="the same equations integrated exactly: 1 m (the dip "
                "located to 1e-7 of a step)",
            )
        )
        if planet == "earth":
            # on Mars the start (265 km) is only 14 of its scale heights up: the term
            # exp(−β y_E) the formula drops moves the dip by 49 m there (8 m on Earth),
            # and the exact integral holds it
            rows.append(
                within(
                    f"{name}: minimum height, against the lecture's formula",
                    "y_min = (1/β) ln(CL S ρ0 / (m β γ²))",
                    y,
                    "m",
                    lecture,
                    abs_=20.0,
                    note="its small-angle step γ²/2 ≈ 1 − cos γ: 20 m",
                )
            )
        rows.append(
            within(
                f"{name}: minimum height",
                f"{printed_ft:,} ft",
                y / FT_M,
                "ft",
                printed_ft,
                rel=3e-3,
                note="printed to 3 figures",
            )
        )
        h = history(flat_model(planet), FIG9_SPEED_MPS, -FIG9_FPA_DEG, alpha_deg=63.0, dt=0.2)
        curves.append(_path(f"{name}, flat planet, no gravity", h))
    return Figure(
        "9",
        "Lifting entry, flat planet: the minimum height",
        "3° below the horizon at 7,900 m/s, CL S/m = 1 ft²/slug, α 63°, the lecture's 1961 "
        "atmospheres on a flat planet without gravity (Fig. 9's approximation).",
        (
            Panel(
                "The first dip",
                X_MI,
                Y_KFT,
                tuple(curves),
                (Mark("237,000 ft (Earth)", y=237.0), Mark("508,000 ft (Mars)", y=508.0)),
            ),
        ),
        tuple(rows),
    )


def fig11() -> Figure:
    m = lecture_model()
    hs = {mph: history(m, mph * MPH_MPS, -3.0, alpha_deg=63.0, dt=0.2) for mph in FIG11_MPH}
    rows = (
        between(
            "26,000 mph: skips out",
            "the tendency to skip out at the highest speeds",
            float(hs[26_000].outcome == OUT_SKIPPED_OUT),
            "",
            0.5,
            1.5,
            note="1: it skips out",
        ),
        between(
            "18,000 mph: stays in and lands",
            "slightly over circular speed",
            float(hs[18_000].outcome == OUT_LANDED),
            "",
            0.5,
            1.5,
            note="1: it lands",
        ),
        between(
            "10,000 mph: turns of the altitude rate",
            "a wavy path at the lowest speeds",
            _turns(hs[10_000]),
            "",
            1.5,
            math.inf,
            note="wavy: it turns more than once",
        ),
    )
    return Figure(
        "11",
        "Effect of entry speed",
        "Earth, 3° below the horizon at 400,000 ft, L/D 1/2 (α 63°), CL S/m = 1 ft²/slug.",
        (
            Panel(
                "Altitude against distance flown",
                X_MI,
                Y_KFT,
                tuple(_path(f"{mph:,} mph", hs[mph]) for mph in FIG11_MPH),
            ),
        ),
        rows,
    )


def fig12() -> Figure:
    m = lecture_model()
    hs = {a: history(m, V_CIRC_EARTH_MPS, -a, alpha_deg=63.0, dt=0.2) for a in FIG12_ANGLES_DEG}
    lo, hi = FIG12_ANGLES_DEG[0], FIG12_ANGLES_DEG[-1]
    dip = {
        a: fly_one(m, V_CIRC_EARTH_MPS, -a, alpha_deg=63.0, dt=0.05)[1][K_DIP_ALT] for a in (lo, hi)
    }
    rows = (
        between(
            f"range at {lo:g}° over range at {hi:g}°",
            "much flatter and longer-range",
            hs[lo].range_m[-1] / hs[hi].range_m[-1],
            "",
            1.0,
            math.inf,
        ),
        between(
            f"first-dip height at {hi:g}° over {lo:g}°'s",
            "the steeper angles lead to oscillatory motion",
            dip[hi] / dip[lo],
            "",
            0.0,
            1.0,
            note="the steeper path dips deeper, and bounces back up",
        ),
        curve_only(f"{hi:g}°: turns of the altitude rate", "oscillatory", _turns(hs[hi]), ""),
    )
    return Figure(
        "12",
        "Effect of entry angle",
        "Earth, circular speed (17,700 mph) at 400,000 ft, L/D 1/2 (α 63°), CL S/m = 1.",
        (
            Panel(
                "Altitude against distance flown",
                X_MI,
                Y_KFT,
                tuple(_path(f"{a:g}°", hs[a]) for a in FIG12_ANGLES_DEG),
            ),
        ),
        rows,
    )


def fig13() -> Figure:
    # the figure's vehicle: its wing loading, whatever α
    m = lecture_model(vehicle=glider_at_wing_loading(FIG13_WING_LOADING_PSF))
    rows, curves = [], []
    for alpha, ld, cl in FIG13_TABLE:
        ld_model = glider_cl(alpha) / glider_cd(alpha)
        rows.append(within(f"α {alpha:g}°: L/D", f"{ld:.2f}", ld_model, "", ld, abs_=0.01))
        rows.append(within(f"α {alpha:g}°: CL", f"{cl:.2f}", glider_cl(alpha), "", cl, abs_=0.01))
        h = history(m, V_CIRC_EARTH_MPS, -3.0, alpha_deg=alpha, dt=0.2)
        curves.append(_path(f"α {alpha:g}°, L/D {ld:.2f}", h))
    return Figure(
        "13",
        "Effect of angle of attack",
        "Earth, circular speed, 3° below the horizon, wing loading 22.7 lb/ft²; "
        "CL = 2 sin²α cos α, CD = 0.03 + 2 sin³α (simplified Newtonian flow).",
        (Panel("Altitude against distance flown", X_MI, Y_KFT, tuple(curves)),),
        tuple(rows),
    )


def fig14() -> Figure:
    hs = [
        history(
            lecture_model(vehicle=lecture_glider(w)), V_CIRC_EARTH_MPS, -3.0, alpha_deg=63.0, dt=0.1
        )
        for w in (1.0, 10.0)
    ]
    exact = math.log(10.0) * scale_height_m("earth")
    rows = []
    for frac in (0.95, 0.7, 0.5, 0.3):
        v = frac * V_CIRC_EARTH_MPS
        shift = at_speed(hs[1], v, "alt_m") - at_speed(hs[0], v, "alt_m")
        rows.append(
            within(
                f"upward shift at {frac:g} of circular speed",
                "about 50,000 ft",
                shift / FT_M,
                "ft",
                exact / FT_M,
                rel=0.03,
                note="exact on a flat planet: ln 10 / β = 55,000 ft",
            )
        )
        n1, n10 = at_speed(hs[0], v, "load_g"), at_speed(hs[1], v, "load_g")
        rows.append(
            within(
                f"load factor at {frac:g} of circular speed, CL S/m 10 over 1",
                "the same at corresponding points",
                n10 / n1,
                "",
                1.0,
                rel=0.06,
                note="g and V²/r change by 0.5 % and 0.26 % across the shift",
            )
        )
    return Figure(
        "14",
        "Effect of wing loading",
        "Earth, circular speed, 3° below the horizon, α 63°, CL S/m = 1 and 10 ft²/slug.",
        (
            Panel(
                "Altitude against distance flown",
                X_MI,
                Y_KFT,
                (_path("CL S/m = 1", hs[0]), _path("CL S/m = 10", hs[1])),
            ),
        ),
        tuple(rows),
    )


def fig15() -> Figure:
    he = history(lecture_model("earth"), V_CIRC_EARTH_MPS, -3.0, alpha_deg=63.0, dt=0.2)
    hm = history(lecture_model("mars"), V_CIRC_MARS_MPS, -3.0, alpha_deg=63.0, dt=0.2)
    ye = at_speed(he, 0.5 * V_CIRC_EARTH_MPS, "alt_m")
    ym = at_speed(hm, 0.5 * V_CIRC_MARS_MPS, "alt_m")
    rows = (
        between(
            "height at half circular speed, Mars over Earth",
            "slows down at much greater heights on Mars",
            ym / ye,
            "",
            1.0,
            math.inf,
        ),
        curve_only("Earth: height at half circular speed", "", ye / FT_M, "ft"),
        curve_only("Mars: height at half circular speed", "", ym / FT_M, "ft"),
    )
    return Figure(
        "15",
        "Earth against Mars",
        "Each at its circular speed, 3° below the horizon at its interface, L/D 1/2 "
        "(α 63°), CL S/m = 1; the lecture's 1961 atmospheres.",
        (
            Panel(
                "Altitude against distance flown",
                X_MI,
                Y_KFT,
                (_path("Earth (17,700 mph)", he), _path("Mars (8,000 mph)", hm)),
            ),
        ),
        rows,
    )
