"""The lecture's set-ups, as the model holds them: its glider at a chosen lift
loading, its flat no-gravity planet, its 1961 atmospheres; one flight or its
history through the very kernel the sim steps.

B. Etkin, *Spacecraft into planetary atmospheres* (1961): Figs. 5-15 fly "the
complete equations of motion given in Fig. 5" on an analogue computer; Figs. 6
and 9 are the flat, no-gravity approximation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from simnode.physics import atmosphere as atm
from simnode.physics.constants import FT_M, G0_MPS2, LBF_N, MPH_MPS, SLUG_KG
from simnode.physics.dynamics import observe
from simnode.physics.integrate import SCRATCH_SHAPE, advance, fly_rows
from simnode.physics.layout import (
    A_ALPHA,
    A_BANK,
    K_ATTACHED,
    K_NEV,
    K_OUTCOME,
    K_PEAK_LOAD,
    K_T,
    NO,
    O_ALT,
    O_FPA,
    O_LAT,
    O_LOAD,
    O_LON,
    O_RHO,
    O_SPEED,
    O_TRAD,
    O_TS,
    OUT_FLYING,
)
from simnode.physics.model import Model
from simnode.physics.planets import PLANETS
from simnode.physics.vehicles import VEHICLES

V_CIRC_EARTH_MPS = 17_700 * MPH_MPS  # the lecture's circular speed (Fig. 1)
V_CIRC_MARS_MPS = 8_000 * MPH_MPS
BALLISTIC = VEHICLES["ballistic"]
FLAT_RADIUS_M = 1e13  # a 1,000 km path drops 0.05 m below a tangent


def glider_cl(alpha_deg: float) -> float:
    """CL of the Fig. 13 glider (simplified Newtonian flow on a flat plate)."""
    a = math.radians(alpha_deg)
    return 2 * math.sin(a) ** 2 * math.cos(a)


def glider_cd(alpha_deg: float) -> float:
    return 0.03 + 2 * math.sin(math.radians(alpha_deg)) ** 3


def lecture_glider(cl_s_over_m_ft2pslug: float = 1.0, alpha_deg: float = 63.0):
    """The Fig. 13 glider with its mass set so that CL S/m is exactly the given value
    (ft²/slug, the lecture's unit) at α."""
    g = VEHICLES["etkin-glider"]
    s_over_m = cl_s_over_m_ft2pslug * FT_M**2 / SLUG_KG / glider_cl(alpha_deg)
    return g.with_(mass_kg=g.area_m2 / s_over_m)


def glider_at_wing_loading(wing_loading_psf: float):
    """The Fig. 13 glider with its mass set for this wing loading W/S (lb/ft²)."""
    g = VEHICLES["etkin-glider"]
    return g.with_(mass_kg=wing_loading_psf * LBF_N / FT_M**2 * g.area_m2 / G0_MPS2)


def flat_model(planet: str = "earth", vehicle=None, **kw) -> Model:
    """The lecture's flat-planet, no-gravity approximation (Figs. 6, 9): a planet of
    radius FLAT_RADIUS_M with gravity off."""
    pl = replace(PLANETS[planet], radius_m=FLAT_RADIUS_M)
    return Model(
        pl,
        atm.preset(planet, "etkin1961"),
        vehicle or lecture_glider(),
        rotating=False,
        gravity="none",
        **kw,
    )


def lecture_model(planet: str = "earth", vehicle=None, **kw) -> Model:
    """Full equations on the lecture's non-rotating planet and 1961 atmosphere."""
    return Model(
        PLANETS[planet],
        atm.preset(planet, "etkin1961"),
        vehicle or lecture_glider(),
        rotating=False,
        **kw,
    )


def scale_height_m(planet: str) -> float:
    return atm.preset(planet, "etkin1961").scale_height_m


def allen_eggers_peak_g(planet: str, v_e_mps: float, gamma_deg: float) -> float:
    """Fig. 6: a_max = β V_E² sin|γ| / (2e), in Earth g."""
    return (
        v_e_mps**2
        * math.sin(math.radians(abs(gamma_deg)))
        / (2 * math.e * scale_height_m(planet))
        / G0_MPS2
    )


def fly_one(model, v_mps, fpa_deg, alpha_deg=0.0, bank_deg=0.0, dt=0.01, alt_m=None):
    """One flight from the interface (or alt_m) heading east: (x, k) at its end."""
    row = model.initial(
        model.ei_alt_m if alt_m is None else alt_m, 0, 0, v_mps, fpa_deg, 90.0, alpha_deg, bank_deg
    )
    X, _, K = fly_rows(model, [row], dt)
    return X[0], K[0]


def angle_for_peak(model, v_mps, target_g, lo_deg, hi_deg, alpha_deg=0.0, iters=30) -> float:
    """The entry angle (deg below the horizon) whose peak load is target_g, bisected
    between lo and hi (the peak grows with the angle)."""
    for _ in range(iters):
        mid = 0.5 * (lo_deg + hi_deg)
        _, k = fly_one(model, v_mps, -mid, alpha_deg=alpha_deg, dt=0.05)
        if k[K_PEAK_LOAD] > target_g:
            hi_deg = mid
        else:
            lo_deg = mid
    return 0.5 * (lo_deg + hi_deg)


@dataclass(frozen=True)
class History:
    """A flight, every step's end: SI units."""

    t_s: np.ndarray
    alt_m: np.ndarray
    range_m: np.ndarray  # along the great circle from the start (the equator, eastward)
    speed_mps: np.ndarray
    fpa_deg: np.ndarray
    load_g: np.ndarray
    trad_k: np.ndarray  # radiation-equilibrium temperature at the stagnation point
    sink_k: np.ndarray  # the heat sink's temperature (Fig. 27)
    rho_kgpm3: np.ndarray
    attached: np.ndarray  # the drag body still towed (bool)
    outcome: int


def history(model, v_mps, fpa_deg, alpha_deg=0.0, bank_deg=0.0, dt=0.1, alt_m=None) -> History:
    """One flight step by step through the kernel (`advance`), from the equator
    eastward, with its observables at each step's end."""
    row = model.initial(
        model.ei_alt_m if alt_m is None else alt_m, 0, 0, v_mps, fpa_deg, 90.0, alpha_deg, bank_deg
    )
    x, a, c, k = (np.array(v, float) for v in row)
    p = model.params()
    ev = np.zeros((8, 3))
    w = np.empty(SCRATCH_SHAPE)
    o = np.zeros(NO)
    out = []
    t = 0.0
    while True:
        observe(x, a[A_ALPHA], a[A_BANK], k[K_ATTACHED], p, model.lnrho, model.aero, o)
        out.append(
            (
                t,
                o[O_ALT],
                o[O_LAT],
                o[O_LON],
                o[O_SPEED],
                o[O_FPA],
                o[O_LOAD],
                o[O_TRAD],
                o[O_TS],
                o[O_RHO],
                k[K_ATTACHED],
            )
        )
        if k[K_OUTCOME] != OUT_FLYING:
            break
        k[K_NEV] = 0
        advance(x, a, c, k, p, model.lnrho, model.aero, dt, 1, ev, w)
        t = float(k[K_T])
    h = np.array(out)
    lat, lon = h[:, 2], h[:, 3]
    # haversine from (0, 0): exact enough on the flat planet's 1e13 m radius too
    central = 2 * np.arcsin(np.sqrt(np.sin(lat / 2) ** 2 + np.cos(lat) * np.sin(lon / 2) ** 2))
    return History(
        t_s=h[:, 0],
        alt_m=h[:, 1],
        range_m=central * model.planet.radius_m,
        speed_mps=h[:, 4],
        fpa_deg=np.degrees(h[:, 5]),
        load_g=h[:, 6],
        trad_k=h[:, 7],
        sink_k=h[:, 8],
        rho_kgpm3=h[:, 9],
        attached=h[:, 10] > 0.0,
        outcome=int(k[K_OUTCOME]),
    )


def at_speed(h: History, v_mps: float, field: str) -> float:
    """A field of the history where the speed first falls to v (linear between steps)."""
    i = int(np.argmax(h.speed_mps <= v_mps))
    y = getattr(h, field)
    f = (h.speed_mps[i - 1] - v_mps) / (h.speed_mps[i - 1] - h.speed_mps[i])
    return float(y[i - 1] + f * (y[i] - y[i - 1]))
