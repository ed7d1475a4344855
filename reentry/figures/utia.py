"""Figs. 24-27: the UTIA transition path, from circular speed at 400,000 ft into the
equilibrium glide, towing a drag body that goes at the match point.

The lecture's family: for each entry angle the drag body (the transition's L/D) that
makes the path meet the glide at M in speed, altitude and flight-path angle, the lift
the same on both sides of M (`jettison = "glide_match"` with no `cd_area_m2`: the
scenario sizes it, simnode/physics/transition.py). The vehicle is the lecture's
glider at α 31° (L/D 1.5 clean); Figs. 26 and 27 are the 4° entry.

The utia-transition preset instead tows a fixed L/D 0.5 body and drops it where lift
plus centrifugal force comes up to weight at the bottom of the dive: drawn beside the
family on Fig. 24.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np

from reentry.figures.figure import Curve, Figure, Mark, Panel, between, curve_only, departs
from reentry.figures.models import history
from simnode.physics.integrate import fly_rows
from simnode.physics.layout import K_PEAK_LOAD
from simnode.scenario import load, parse

FAMILY = """
[meta]
name = "utia-family"
description = "UTIA transition path: the drag body sized for the glide match"
[planet]
name = "earth"
atmosphere = "etkin1961"
rotating = false
[vehicle]
preset = "etkin-glider"
[vehicle.drag_body]
mass_kg = 450.0
jettison = "glide_match"
[entry]
speed_mps = 7912.9
fpa_deg = {fpa}
heading_deg = 90.0
[control]
alpha_deg = 31.0
"""
FIG24_ANGLES_RAD = tuple(np.round(np.arange(0.02, 0.1401, 0.01), 3))
FIG26_ANGLE_DEG = 4.0
DRAG_BODY_NOSE_M = 20 * 0.3048  # the lecture's 20 ft stagnation-point radius
DT_S = 0.05


def family(fpa_deg: float):
    """The family's scenario at this entry angle (deg below the horizon), sized."""
    return parse(FAMILY.format(fpa=-abs(fpa_deg)), f"utia-family-{fpa_deg:g}.toml")


def _peak_g(sc) -> float:
    _, _, K = fly_rows(sc.model, [sc.initial()], DT_S)
    return float(K[0, K_PEAK_LOAD])


def _at_peak_value(angles, peaks, value) -> float:
    """The angle at which the peak load first reaches value (linear between angles)."""
    a, p = np.asarray(angles), np.asarray(peaks)
    if not (p[0] < value <= p.max()):
        return math.nan
    i = int(np.argmax(p >= value))
    return float(a[i - 1] + (value - p[i - 1]) / (p[i] - p[i - 1]) * (a[i] - a[i - 1]))


def fig24() -> Figure:
    fam = [_peak_g(family(math.degrees(a))) for a in FIG24_ANGLES_RAD]
    preset_text = load("utia-transition").toml_text
    fixed = []
    for a in FIG24_ANGLES_RAD:
        txt = preset_text.replace("fpa_deg = -4.0", f"fpa_deg = {-math.degrees(a):.6f}")
        fixed.append(_peak_g(parse(txt, "utia-transition.toml")))
    a10 = _at_peak_value(FIG24_ANGLES_RAD, fam, 10.0)
    a10_fixed = _at_peak_value(FIG24_ANGLES_RAD, fixed, 10.0)
    rows = (
        between(
            "the family: entry angle of 10 g",
            "about 0.09 rad (about 5°)",
            a10,
            "rad",
            0.08,
            0.10,
            reference=0.09,
            note="'about': ±0.01 rad",
        ),
        curve_only(
            "the fixed L/D 0.5 body (preset): entry angle of 10 g",
            "",
            a10_fixed,
            "rad",
            note="a fixed body dropped at the bottom of the dive: not the lecture's "
            "family, whose peak comes at shallower angles",
        ),
    )
    return Figure(
        "24",
        "Peak load factor of the transition path",
        "From circular speed at 400,000 ft, the glider at α 31° towing a drag body that "
        "goes at the match point; the family sizes the body for each entry angle so "
        "that the path meets the equilibrium glide.",
        (
            Panel(
                "Load factor against entry angle",
                "entry angle below the horizon (rad)",
                "peak load factor (Earth g)",
                (
                    Curve.of("the family (body sized for the glide match)", FIG24_ANGLES_RAD, fam),
                    Curve.of(
                        "utia-transition preset (fixed L/D 0.5 body)",
                        FIG24_ANGLES_RAD,
                        fixed,
                        dashed=True,
                    ),
                ),
                (Mark("10 g, the human tolerance", y=10.0), Mark("about 0.09 rad", x=0.09)),
            ),
        ),
        rows,
    )


def vehicle_share(sc, h) -> float:
    """The fraction of the kinetic energy at entry dissipated at the vehicle: the whole
    drag work, shared while the body is towed in the ratio of the two CD × S."""
    m, v = sc.model, sc.model.vehicle
    db = v.drag_body
    cd_s = float(v.coefficients(sc.alpha_deg)[1][0]) * v.area_m2
    mu, r0 = m.planet.mu_m3ps2, m.planet.radius_m
    e = 0.5 * h.speed_mps**2 - mu / (r0 + h.alt_m)  # specific mechanical energy
    towed = h.attached[:-1]
    mass = np.where(towed, v.mass_kg + db.mass_kg, v.mass_kg)
    share = np.where(towed, cd_s / (cd_s + db.cd_area_m2), 1.0)
    work_at_vehicle = float(np.sum(share * mass * -np.diff(e)))
    return work_at_vehicle / (0.5 * (v.mass_kg + db.mass_kg) * h.speed_mps[0] ** 2)


@functools.cache
def _flown(fpa_deg: float):
    """The family's flight at this angle, step by step (Figs. 25-27 share the 4° one)."""
    sc = family(fpa_deg)
    return sc, history(sc.model, sc.start.speed_mps, sc.start.fpa_deg, sc.alpha_deg, dt=0.1)


def fig25() -> Figure:
    angles = (1.0, 2.0, 3.0, 4.0, 4.5, 5.0, 6.0)
    shares = [vehicle_share(*_flown(a)) for a in angles]
    at45 = shares[angles.index(4.5)]
    rows = (
        between(
            "share at the vehicle, 4.5° entry",
            "something like 20-30 % near 4°-5°",
            at45,
            "",
            0.2,
            0.3,
        ),
        curve_only("share at the vehicle, 2° entry", "", shares[angles.index(2.0)], ""),
    )
    return Figure(
        "25",
        "Energy dissipated at the vehicle",
        "The family of Fig. 24: the fraction of the kinetic energy at entry that the "
        "vehicle's own drag dissipates; the rest goes into the drag body.",
        (
            Panel(
                "Fraction of the energy dissipated at the vehicle",
                "entry angle below the horizon (deg)",
                "fraction of the kinetic energy at entry (-)",
                (Curve.of("the family", angles, shares),),
                (Mark("20-30 % near 4°-5°", y=0.25),),
            ),
        ),
        rows,
    )


def _rankine(t_k):
    return np.asarray(t_k) * 1.8


def fig26() -> Figure:
    sc, h = _flown(FIG26_ANGLE_DEG)
    body = h.trad_k * (sc.model.vehicle.nose_radius_m / DRAG_BODY_NOSE_M) ** 0.125
    towed = h.attached
    clean = sc.model.vehicle.with_(drag_body=None)
    hc = history(
        replace(sc.model, vehicle=clean), sc.start.speed_mps, sc.start.fpa_deg, sc.alpha_deg, dt=0.1
    )
    rows = (
        curve_only(
            "vehicle: peak stagnation temperature",
            "fairly high, within the capabilities of modern materials",
            float(_rankine(h.trad_k.max())),
            "°R",
        ),
        curve_only(
            "drag body: peak stagnation temperature", "", float(_rankine(body[towed].max())), "°R"
        ),
        between(
            "vehicle's peak with the body over without it",
            "not reduced to a low value by the drag body",
            float(h.trad_k.max() / hc.trad_k.max()),
            "",
            0.8,
            1.05,
        ),
    )
    return Figure(
        "26",
        "Stagnation temperatures of the vehicle and the drag body",
        "The family's 4° entry: radiation equilibrium at the stagnation points, the "
        "vehicle's 2 ft radius and the drag body's 20 ft (while it is towed).",
        (
            Panel(
                "Radiation-equilibrium temperature at the stagnation points",
                "time from entry (s)",
                "temperature (°R)",
                (
                    Curve.of("vehicle (R = 2 ft)", h.t_s, _rankine(h.trad_k)),
                    Curve.of("drag body (R = 20 ft)", h.t_s[towed], _rankine(body[towed])),
                ),
                (Mark("match point", x=float(h.t_s[np.argmin(towed)])),),
            ),
        ),
        rows,
    )


def fig27() -> Figure:
    sc, h = _flown(FIG26_ANGLE_DEG)
    v = sc.model.vehicle
    average = h.trad_k * v.heatsink_q_fraction**0.25  # the surface's mean flux: a fraction
    peak = float(_rankine(h.sink_k.max()))
    rows = (
        departs(
            "heat sink: peak temperature",
            "only about 800 °R (340 °F)",
            peak,
            "°R",
            800.0,
            note=f"the model's heat sink takes {v.heatsink_q_fraction:g} of the "
            "stagnation-point flux over the surface, an assumption (the lecture does not "
            "give its mean flux): its rise above the start is about half the lecture's",
        ),
        between(
            "heat sink over the average radiation-equilibrium peak",
            "the transient is far below radiation equilibrium",
            peak / float(_rankine(average.max())),
            "",
            0.0,
            1.0,
        ),
    )
    return Figure(
        "27",
        "Average radiation-equilibrium and transient temperatures",
        "The family's 4° entry: the radiation-equilibrium temperature of the surface's "
        "mean flux, and the heat sink (50 % of the vehicle's mass, steel) absorbing it.",
        (
            Panel(
                "The vehicle's average temperatures",
                "time from entry (s)",
                "temperature (°R)",
                (
                    Curve.of("radiation equilibrium (mean flux)", h.t_s, _rankine(average)),
                    Curve.of("transient: the heat sink", h.t_s, _rankine(h.sink_k)),
                ),
                (Mark("about 800 °R", y=800.0),),
            ),
        ),
        rows,
    )
