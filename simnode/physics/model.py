"""One entry problem, packed for the kernels: planet + atmosphere + vehicle + limits.

`Model.params()` gives the parameter row every kernel reads (layout P_*);
`Model.initial(...)` the state, actuator, command and tracker rows for a
start. Dispersions (density factor, wind) are parameters too, so a batch can
carry a different one on every row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from simnode.physics.atmosphere import Atmosphere
from simnode.physics.constants import FT_M
from simnode.physics.frames import from_flight
from simnode.physics.layout import (
    A_ALPHA,
    A_BANK,
    C_ALPHA,
    C_ATTACHED,
    C_BANK,
    GRAV_CONSTANT,
    GRAV_INVERSE_SQUARE,
    GRAV_NONE,
    K_ATTACHED,
    K_BAD_VAR,
    K_ENTERED,
    K_LAT0,
    K_LON0,
    K_PEAK_LOAD,
    K_T_JETTISON,
    NA,
    NC,
    NK,
    NP,
    NX,
    P_DENS_FACTOR,
    P_G_CONST,
    P_GRAV_MODE,
    P_H_EI,
    P_H_END,
    P_HEAT_LIMIT,
    P_K_SG,
    P_LOAD_LIMIT,
    P_MU,
    P_OMEGA,
    P_RADIUS,
    P_T_MAX,
    P_V_END,
    P_WIND_E,
    P_WIND_N,
    X_Q,
    X_TS,
)
from simnode.physics.planets import Planet
from simnode.physics.vehicles import Vehicle

GRAVITY_MODES = {
    "inverse_square": GRAV_INVERSE_SQUARE,
    "constant": GRAV_CONSTANT,
    "none": GRAV_NONE,
}
DEFAULT_END_ALT_M = 100_000.0 * FT_M  # the lecture: ~100,000 ft, low supersonic


@dataclass(frozen=True)
class Model:
    planet: Planet
    atmosphere: Atmosphere
    vehicle: Vehicle
    rotating: bool = True
    gravity: str = "inverse_square"
    entry_interface_m: float | None = None
    end_alt_m: float = DEFAULT_END_ALT_M  # ≤ 0: not used
    end_speed_mps: float = 0.0  # ≤ 0: not used
    load_limit_g: float = 10.0  # lecture Fig. 3
    heat_limit_wpm2: float = 0.0  # ≤ 0: not used
    density_factor: float = 1.0
    wind_mps: float = 0.0
    wind_from_deg: float = 270.0  # meteorological: from the west
    t_max_s: float = 4 * 3600.0

    @property
    def ei_alt_m(self) -> float:
        if self.entry_interface_m is not None:
            return self.entry_interface_m
        if self.atmosphere.entry_interface_m is not None:
            return self.atmosphere.entry_interface_m
        return self.planet.entry_interface_m

    def with_(self, **kw) -> "Model":
        return replace(self, **kw)

    def params(self) -> np.ndarray:
        p = np.zeros(NP)
        pl = self.planet
        p[P_MU] = pl.mu_m3ps2
        p[P_RADIUS] = pl.radius_m
        p[P_OMEGA] = pl.omega_radps if self.rotating else 0.0
        p[P_GRAV_MODE] = GRAVITY_MODES[self.gravity]
        p[P_G_CONST] = pl.surface_gravity_mps2
        self.atmosphere.pack(p)
        p[P_DENS_FACTOR] = self.density_factor
        # wind blowing *from* wind_from_deg: its velocity points the other way
        to = math.radians(self.wind_from_deg + 180.0)
        p[P_WIND_E] = self.wind_mps * math.sin(to)
        p[P_WIND_N] = self.wind_mps * math.cos(to)
        p[P_K_SG] = pl.sutton_graves_k
        self.vehicle.pack(p)
        p[P_H_EI] = self.ei_alt_m
        p[P_H_END] = self.end_alt_m
        p[P_V_END] = self.end_speed_mps
        p[P_LOAD_LIMIT] = self.load_limit_g
        p[P_HEAT_LIMIT] = self.heat_limit_wpm2
        p[P_T_MAX] = self.t_max_s
        return p

    @property
    def lnrho(self) -> np.ndarray:
        return self.atmosphere.table_lnrho

    @property
    def aero(self) -> np.ndarray:
        return self.vehicle.table_array()

    def initial(
        self,
        alt_m,
        lat_deg,
        lon_deg,
        speed_mps,
        fpa_deg,
        heading_deg,
        alpha_deg,
        bank_deg,
        attached: bool | None = None,
    ):
        """(x, a, c, k) rows for a start at the given flight state and trim."""
        x = np.zeros(NX)
        x[:6] = from_flight(
            alt_m, lat_deg, lon_deg, speed_mps, fpa_deg, heading_deg, self.planet.radius_m
        )
        x[X_Q] = 0.0
        x[X_TS] = self.vehicle.initial_temp_k
        if attached is None:
            attached = self.vehicle.drag_body is not None
        a = np.zeros(NA)
        v = self.vehicle
        a[A_ALPHA] = math.radians(min(max(alpha_deg, v.alpha_min_deg), v.alpha_max_deg))
        a[A_BANK] = math.radians(min(max(bank_deg, -v.bank_max_deg), v.bank_max_deg))
        c = np.zeros(NC)
        c[C_ALPHA], c[C_BANK], c[C_ATTACHED] = a[A_ALPHA], a[A_BANK], float(attached)
        k = np.zeros(NK)
        k[K_ATTACHED] = float(attached)
        k[K_ENTERED] = 1.0 if alt_m <= self.ei_alt_m else 0.0
        k[K_T_JETTISON] = -1.0
        k[K_PEAK_LOAD] = 0.0
        k[K_LAT0], k[K_LON0] = lat_deg, lon_deg
        k[K_BAD_VAR] = -1.0
        return x, a, c, k
