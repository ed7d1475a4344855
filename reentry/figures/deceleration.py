"""Figs. 7 and 10: the peak deceleration against the entry angle, ballistic and with lift.

Fig. 7 is the Allen-Eggers result of Fig. 6 (constant γ, no gravity) at circular
speed: a_max = βV² sin|γ| / 2e. Fig. 10 (after Sellars) adds lift, at 35,000 ft/s
from 400,000 ft. The simulated points fly the full equations of Fig. 5 on the
lecture's non-rotating planet and 1961 atmosphere, with a body of no lift (or of
the given L/D), to the ground.
"""

from __future__ import annotations

import math

import numpy as np

from reentry.figures.figure import Curve, Figure, Mark, Panel, between, departs, within
from reentry.figures.models import (
    BALLISTIC,
    V_CIRC_EARTH_MPS,
    V_CIRC_MARS_MPS,
    allen_eggers_peak_g,
    angle_for_peak,
    fly_one,
    lecture_model,
)
from simnode.physics.constants import FT_M
from simnode.physics.layout import K_OUTCOME, K_PEAK_LOAD, OUT_SKIPPED_OUT

FIG7_ANGLES_DEG = (1.0, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0)
FIG10_SPEED_MPS = 35_000 * FT_M
FIG10_ANGLES_DEG = tuple(np.arange(3.0, 12.01, 0.5))
FIG10_LD = (0.0, 0.05, 0.5, 1.0)


def _ballistic(planet: str, end_speed_mps: float, ld: float = 0.0):
    return lecture_model(
        planet,
        vehicle=BALLISTIC.with_(cl=ld * BALLISTIC.cd),
        end_alt_m=0.0,
        end_speed_mps=end_speed_mps,
    )


def _peaks(model, v_mps, angles_deg, skips: bool = False):
    """Peak load (g) of each entry angle; where the path skips out, NaN, or with skips
    the peak of the pass it made (Fig. 10's lifting paths at 35,000 ft/s)."""
    out = []
    for a in angles_deg:
        _, k = fly_one(model, v_mps, -a, dt=0.05)
        skipped = k[K_OUTCOME] == OUT_SKIPPED_OUT
        out.append(math.nan if skipped and not skips else k[K_PEAK_LOAD])
    return np.array(out)


def _fig7_rows(ae_vert, full_vert, ae10_e, full10_e, ae10_m, full10_m) -> tuple:
    return (
        within(
            "Earth, vertical: Allen-Eggers",
            "almost 160 g",
            ae_vert,
            "g",
            160.0,
            rel=0.02,
            note="read off a plot: ±2 %",
        ),
        between(
            "Earth, vertical: full equations over Allen-Eggers",
            "almost 160 g",
            full_vert / ae_vert - 1.0,
            "",
            0.0,
            0.06,
            note="gravity keeps accelerating a vertical plunge: more than Allen-Eggers, "
            "by under 6 %",
        ),
        within(
            "Earth: 10 g entry angle, Allen-Eggers",
            "of the order of 4-5°",
            ae10_e,
            "°",
            3.57,
            abs_=0.05,
            note="the calculation itself gives 3.57°; 4-5° is a reading of the figure",
        ),
        between(
            "Earth: 10 g entry angle, full equations",
            "of the order of 4-5°",
            full10_e,
            "°",
            2.5,
            ae10_e,
            note="gravity steepens a shallow path before the peak, so "
            "the peak comes higher than the constant-γ estimate: a smaller angle",
        ),
        between(
            "Mars: 10 g entry angle, Allen-Eggers", "of the order of 50°", ae10_m, "°", 45.0, 55.0
        ),
        between(
            "Mars: 10 g entry angle, full equations",
            "of the order of 50°",
            full10_m,
            "°",
            40.0,
            ae10_m,
            note="as on Earth, and longer: a lower speed, a deeper atmosphere",
        ),
    )


def fig7() -> Figure:
    earth, mars = _ballistic("earth", 100.0), _ballistic("mars", 50.0)
    ae_vert = allen_eggers_peak_g("earth", V_CIRC_EARTH_MPS, 90.0)
    _, k = fly_one(earth, V_CIRC_EARTH_MPS, -90.0)
    full_vert = float(k[K_PEAK_LOAD])
    ae10_e = math.degrees(math.asin(10.0 / ae_vert))
    full10_e = angle_for_peak(earth, V_CIRC_EARTH_MPS, 10.0, 1.0, 20.0)
    ae10_m = math.degrees(math.asin(10.0 / allen_eggers_peak_g("mars", V_CIRC_MARS_MPS, 90.0)))
    full10_m = angle_for_peak(mars, V_CIRC_MARS_MPS, 10.0, 20.0, 89.0)
    fine = np.linspace(0.5, 90.0, 180)
    curves = ()
    for planet, v, model in (("earth", V_CIRC_EARTH_MPS, earth), ("mars", V_CIRC_MARS_MPS, mars)):
        name = planet.title()
        curves += (
            Curve.of(
                f"{name}, Allen-Eggers (Fig. 6)",
                fine,
                [allen_eggers_peak_g(planet, v, a) for a in fine],
                dashed=True,
            ),
            Curve.of(f"{name}, full equations", FIG7_ANGLES_DEG, _peaks(model, v, FIG7_ANGLES_DEG)),
        )
    rows = _fig7_rows(ae_vert, full_vert, ae10_e, full10_e, ae10_m, full10_m)
    return Figure(
        "7",
        "Peak deceleration of a ballistic entry",
        "At circular speed (17,700 mph on Earth, 8,000 mph on Mars), from the lecture's "
        "1961 atmospheres; the full equations fly a body of no lift to the ground.",
        (
            Panel(
                "Peak deceleration against entry angle",
                "entry angle below the horizon (deg)",
                "peak deceleration (Earth g)",
                curves,
                (
                    Mark("10 g, the human tolerance", y=10.0),
                    Mark("almost 160 g", x=90.0, y=160.0),
                    Mark("Earth 4-5°", x=4.5),
                    Mark("Mars ~50°", x=50.0),
                ),
                log_y=True,
            ),
        ),
        rows,
    )


def fig10() -> Figure:
    peaks = {
        ld: _peaks(_ballistic("earth", 100.0, ld), FIG10_SPEED_MPS, FIG10_ANGLES_DEG, skips=True)
        for ld in FIG10_LD
    }
    a10 = angle_for_peak(_ballistic("earth", 100.0), FIG10_SPEED_MPS, 10.0, 0.5, 20.0)
    _, k0 = fly_one(_ballistic("earth", 100.0, 0.0), FIG10_SPEED_MPS, -a10, dt=0.05)
    _, k1 = fly_one(_ballistic("earth", 100.0, 0.05), FIG10_SPEED_MPS, -a10, dt=0.05)
    ratio = float(k1[K_PEAK_LOAD] / k0[K_PEAK_LOAD])
    _, k8 = fly_one(_ballistic("earth", 100.0, 1.0), FIG10_SPEED_MPS, -8.0, dt=0.05)
    rows = (
        between(
            "the ballistic 10 g entry angle",
            "about 6°",
            a10,
            "°",
            5.5,
            6.5,
            note="'at entry angles such as 6° for which the ballistic entry would lead "
            "to about a 10 g acceleration'",
        ),
        departs(
            "L/D 1/20 at that angle: its peak over the ballistic one",
            "less than half",
            ratio,
            "",
            0.5,
            note="the full equations give a quarter off, not half: Sellars' curves come "
            "from an approximate theory of lifting entry; the model flies the complete "
            "equations of Fig. 5",
        ),
        between(
            "L/D 1.0 at 8°: peak deceleration",
            "moderate decelerations up to 7-8°",
            float(k8[K_PEAK_LOAD]),
            "g",
            0.0,
            10.0,
            note="'moderate': under the 10 g tolerance (this path skips out after its "
            "pass, at 35,000 ft/s)",
        ),
    )
    curves = tuple(
        Curve.of("ballistic" if ld == 0 else f"L/D {ld:g}", FIG10_ANGLES_DEG, peaks[ld])
        for ld in FIG10_LD
    )
    return Figure(
        "10",
        "Peak deceleration against entry angle and L/D",
        "Earth, 35,000 ft/s at 400,000 ft (an interplanetary return), the full equations "
        "to the ground, lift up; a path that skips out (with lift, most of them at this "
        "speed) is drawn with the peak of its pass.",
        (
            Panel(
                "Peak deceleration, with lift",
                "entry angle below the horizon at 400,000 ft (deg)",
                "peak deceleration (Earth g)",
                curves,
                (Mark("10 g", y=10.0), Mark("ballistic 10 g at about 6°", x=6.0)),
            ),
        ),
        rows,
    )
