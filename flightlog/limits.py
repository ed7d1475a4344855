"""The load and heat-rate limits as lines in the altitude–speed plane.

At a given trim, the load factor (aerodynamic acceleration / g0) and the stagnation
heat rate depend on the state only through the density at the altitude and the
air-relative speed: for every speed there is one altitude below which the vehicle is
over the limit. `limit_lines` finds it by bisection, evaluating the sim's own
observables (simnode.physics.dynamics.observables: the same forces, atmosphere and
Sutton–Graves heating as the flight) in still air, so the lines are the model's
limits for that trim, not an approximation of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simnode.physics.dynamics import observables
from simnode.physics.layout import NX, O_LOAD, O_Q, P_WIND_E, P_WIND_N, X_TS
from simnode.physics.model import Model

TOP_ALT_M = 300_000.0
BISECTIONS = 40  # 300 km / 2^40: well under a millimetre


@dataclass(frozen=True)
class LimitLine:
    """Where one quantity reaches its limit: alt_m[i] at speed_mps[i] (NaN where the
    vehicle stays under it at any altitude, e.g. too slow)."""

    what: str  # "load" | "heat rate"
    limit: float  # g, or W/m²
    alpha_deg: float
    drag_body_attached: bool
    speed_mps: np.ndarray
    alt_m: np.ndarray


def _altitude_at(model: Model, speeds_mps, u_row, column: int, limit: float) -> np.ndarray:
    """Per speed, the altitude where observable `column` equals limit (it falls with
    altitude): NaN if it is under the limit even on the ground."""
    v = np.asarray(speeds_mps, dtype=float)
    n = v.shape[0]
    p = model.params()
    p[P_WIND_E] = p[P_WIND_N] = 0.0
    P = np.tile(p, (n, 1))
    U = np.tile(u_row, (n, 1))
    R = model.planet.radius_m

    def value(h):
        X = np.zeros((n, NX))
        X[:, 0] = R + h  # over lat 0, lon 0, flying east, level
        X[:, 4] = v
        X[:, X_TS] = model.vehicle.initial_temp_k
        return observables(X, U, P, model.lnrho, model.aero)[:, column]

    lo, hi = np.zeros(n), np.full(n, TOP_ALT_M)
    over_at_ground = value(lo) >= limit
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        over = value(mid) >= limit
        lo = np.where(over, mid, lo)
        hi = np.where(over, hi, mid)
    return np.where(over_at_ground, 0.5 * (lo + hi), np.nan)


def limit_lines(
    model: Model,
    alpha_deg: float,
    drag_body_attached: bool,
    v_max_mps: float,
    n: int = 120,
) -> list[LimitLine]:
    """The load line (and the heat-rate line, if the model has a heat limit) for the
    trim α (any σ: neither depends on the bank), from 0 to v_max_mps."""
    speeds = np.linspace(v_max_mps / n, v_max_mps, n)
    attached = bool(drag_body_attached and model.vehicle.drag_body is not None)
    u = np.array([math.radians(alpha_deg), 0.0, float(attached)])
    out = []
    for what, column, limit in (
        ("load", O_LOAD, model.load_limit_g),
        ("heat rate", O_Q, model.heat_limit_wpm2),
    ):
        if limit > 0:
            alt = _altitude_at(model, speeds, u, column, limit)
            out.append(LimitLine(what, float(limit), alpha_deg, attached, speeds, alt))
    return out
