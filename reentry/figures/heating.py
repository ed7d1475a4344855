"""Fig. 17: the stagnation-point temperature against wing loading.

The lecture's Fig. 17 is a Dyna-Soar study: radiation-equilibrium temperatures of a
glider "at about 20,000 fps", the stagnation point of a vehicle of 20 lb/ft² reaching
"substantially higher than 3,000 °F ... at about 250,000 ft ... the speed about
22,000 ft per second". A path that is still at 22,000 ft/s when it heats most starts
faster: it is flown here from circular speed (25,900 ft/s), 1° below the horizon, with
the lecture's glider (L/D 1/2 at α 63°, a 2 ft nose radius, emissivity 0.8) at three
wing loadings.
"""

from __future__ import annotations

import numpy as np

from reentry.figures.figure import Curve, Figure, Mark, Panel, between, departs, within
from reentry.figures.models import glider_at_wing_loading, history, lecture_model
from simnode.physics.constants import FT_M

FIG17_SPEED_MPS = 25_900 * FT_M
FIG17_FPA_DEG = 1.0
FIG17_ALPHA_DEG = 63.0
FIG17_WING_LOADINGS_PSF = (10.0, 20.0, 40.0)


def _fahrenheit(t_k):
    return np.asarray(t_k) * 1.8 - 459.67


def _flight(wing_loading_psf: float):
    m = lecture_model(vehicle=glider_at_wing_loading(wing_loading_psf))
    return history(m, FIG17_SPEED_MPS, -FIG17_FPA_DEG, alpha_deg=FIG17_ALPHA_DEG, dt=0.5)


def fig17() -> Figure:
    hs = {w: _flight(w) for w in FIG17_WING_LOADINGS_PSF}
    peaks = {w: int(np.argmax(h.trad_k)) for w, h in hs.items()}
    h20, i20 = hs[20.0], peaks[20.0]
    t_peak = {w: float(_fahrenheit(hs[w].trad_k[i])) for w, i in peaks.items()}
    rows = (
        within(
            "20 lb/ft²: altitude of the hottest point",
            "about 250,000 ft",
            h20.alt_m[i20] / FT_M,
            "ft",
            250_000.0,
            rel=0.15,
            note="'about': read off the figure",
        ),
        within(
            "20 lb/ft²: speed there",
            "about 22,000 ft/s",
            h20.speed_mps[i20] / FT_M,
            "ft/s",
            22_000.0,
            rel=0.1,
        ),
        departs(
            "20 lb/ft²: peak stagnation temperature",
            "substantially higher than 3,000 °F",
            t_peak[20.0],
            "°F",
            3000.0,
            note="the lecture's glider has a 2 ft nose radius; the equilibrium "
            "temperature goes as R^(-1/8), and 3,000 °F here would take a nose of "
            "about 0.45 ft, which the Dyna-Soar study does not give",
        ),
        between(
            "peak temperature: 40 lb/ft² over 10 lb/ft²",
            "a lighter loading is cooler",
            t_peak[40.0] - t_peak[10.0],
            "°F",
            0.0,
            np.inf,
        ),
    )
    curves = tuple(
        Curve.of(f"{w:g} lb/ft²", _fahrenheit(h.trad_k), h.alt_m / FT_M / 1e3)
        for w, h in hs.items()
    )
    return Figure(
        "17",
        "Stagnation-point temperature and wing loading",
        "Earth, from circular speed 1° below the horizon, the lecture's glider at α 63° "
        "(2 ft nose radius, emissivity 0.8), radiation equilibrium at the stagnation point.",
        (
            Panel(
                "Radiation-equilibrium temperature at the stagnation point",
                "temperature (°F)",
                "altitude (thousands of ft)",
                curves,
                (Mark("3,000 °F", x=3000.0), Mark("250,000 ft", y=250.0)),
            ),
        ),
        rows,
    )
