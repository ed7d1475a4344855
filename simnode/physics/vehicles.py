"""Vehicles: mass, reference area, aerodynamics, nose, heat sink, attitude limits.

- "etkin-glider": the lecture's Newtonian delta glider (Fig. 13), W/S =
  22.7 lb/ft² (10,000 lb on 440.5 ft²); at α = 63° CL S/m = 1.02 ft²/slug,
  the value of Figs. 9, 11, 12, 14, 15. Nose radius 2 ft (Fig. 26).
- "capsule": a low-L/D lunar-return capsule of Apollo size (5,560 kg, 3.9 m
  diameter, heat-shield radius 4.7 m); hypersonic table with trim L/D 0.30
  at α = 20° (α measured from the heat-shield axis); flown at trim and
  steered by bank (`steering = "bank_only"`: its α range is the table's, but
  a capsule trims where its centre of mass puts it, it does not fly α).
- "ballistic": a non-lifting body, CD = 1, m/(CD S) = 1000 kg/m².
- "custom": everything from the scenario file.
An optional towed drag body (parachute or ballute; UTIA transition path,
Figs. 23-27) adds drag, not lift, until it is jettisoned.

Steering: what the guidance may command. "bank_only": the vehicle flies at
its trim α and is steered by the bank angle alone; "alpha_bank": by both.
Unset, it is bank_only when the α range is a single value.

Heat sink (Fig. 27): 50 % of the mass with the specific heat of steel
(460 J/kg/K) absorbs the mean heat rate over the heated area; the mean is a
fraction `heatsink_q_fraction` of the stagnation value (an assumption of this
model, set per vehicle: the lecture does not give it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from simnode.physics.aero import _coefficients_vec
from simnode.physics.constants import FT_M, G0_MPS2, LBF_N
from simnode.physics.layout import (
    AERO_CONSTANT,
    AERO_NEWTONIAN_DELTA,
    AERO_TABLE,
    JETTISON_COMMAND,
    JETTISON_GLIDE_MATCH,
    JETTISON_MATCH_POINT,
    NP,
    P_AERO_MODE,
    P_ALPHA_ACC_MAX,
    P_ALPHA_MAX,
    P_ALPHA_MIN,
    P_ALPHA_RATE_MAX,
    P_AREA,
    P_BANK_ACC_MAX,
    P_BANK_MAX,
    P_BANK_RATE_MAX,
    P_CD_CONST,
    P_CL_CONST,
    P_DB_CDA,
    P_DB_MASS,
    P_EMISS,
    P_HS_AREA,
    P_HS_MCP,
    P_HS_QFRAC,
    P_JETTISON_MODE,
    P_MASS,
    P_NOSE_R,
)

JETTISON_MODES = {
    "command": JETTISON_COMMAND,
    "match_point": JETTISON_MATCH_POINT,
    "glide_match": JETTISON_GLIDE_MATCH,
}


@dataclass(frozen=True)
class DragBody:
    cd_area_m2: float  # CD × S of the towed body
    mass_kg: float = 0.0  # dropped with it
    jettison: str = "command"  # "command" | "match_point" | "glide_match" (layout.py)


@dataclass(frozen=True)
class Vehicle:
    name: str
    mass_kg: float
    area_m2: float
    aero_mode: int
    cl: float = 0.0  # AERO_CONSTANT
    cd: float = 0.0  # AERO_CONSTANT; CD0 for the Newtonian delta
    aero_table: tuple = ()  # ((alpha_deg, cl, cd), ...) for AERO_TABLE
    nose_radius_m: float = 1.0
    emissivity: float = 0.8
    heatsink_mass_fraction: float = 0.5
    heatsink_cp_jpkgk: float = 460.0
    heatsink_area_m2: float = 1.0
    heatsink_q_fraction: float = 0.01
    initial_temp_k: float = 300.0
    alpha_min_deg: float = 0.0
    alpha_max_deg: float = 0.0
    bank_max_deg: float = 180.0
    alpha_rate_dps: float = 5.0
    alpha_accel_dps2: float = 5.0
    bank_rate_dps: float = 20.0
    bank_accel_dps2: float = 10.0
    default_alpha_deg: float = 0.0
    drag_body: DragBody | None = None
    steering: str | None = None  # "bank_only" | "alpha_bank"; None: by the α range

    def with_(self, **kw) -> "Vehicle":
        return replace(self, **kw)

    @property
    def steering_mode(self) -> str:
        """How the vehicle is steered: its `steering`, or, unset, bank_only when its
        α range is a single value (nothing to fly in α) and alpha_bank otherwise."""
        if self.steering is not None:
            return self.steering
        return "bank_only" if self.alpha_max_deg <= self.alpha_min_deg else "alpha_bank"

    def table_array(self) -> np.ndarray:
        """(n, 3) α (rad), CL, CD; a dummy row where there is no table."""
        if not self.aero_table:
            return np.zeros((1, 3))
        t = np.array(self.aero_table, dtype=float)
        t[:, 0] = np.radians(t[:, 0])
        return t

    def pack(self, p: np.ndarray) -> None:
        """Write this vehicle into the kernels' parameter row p (the P_* slots)."""
        v = self
        p[P_MASS] = v.mass_kg
        p[P_AREA] = v.area_m2
        p[P_AERO_MODE] = v.aero_mode
        p[P_CL_CONST] = v.cl
        p[P_CD_CONST] = v.cd
        db = v.drag_body
        p[P_DB_CDA] = db.cd_area_m2 if db else 0.0
        p[P_DB_MASS] = db.mass_kg if db else 0.0
        p[P_JETTISON_MODE] = JETTISON_MODES[db.jettison] if db else JETTISON_COMMAND
        p[P_NOSE_R] = v.nose_radius_m
        p[P_EMISS] = v.emissivity
        p[P_HS_MCP] = v.heatsink_mass_fraction * v.mass_kg * v.heatsink_cp_jpkgk
        p[P_HS_AREA] = v.heatsink_area_m2
        p[P_HS_QFRAC] = v.heatsink_q_fraction
        p[P_ALPHA_MIN] = math.radians(v.alpha_min_deg)
        p[P_ALPHA_MAX] = math.radians(v.alpha_max_deg)
        p[P_BANK_MAX] = math.radians(v.bank_max_deg)
        p[P_ALPHA_RATE_MAX] = math.radians(v.alpha_rate_dps)
        p[P_ALPHA_ACC_MAX] = math.radians(v.alpha_accel_dps2)
        p[P_BANK_RATE_MAX] = math.radians(v.bank_rate_dps)
        p[P_BANK_ACC_MAX] = math.radians(v.bank_accel_dps2)

    def coefficients(self, alpha_deg):
        """(CL, CD) at α (deg), arrays welcome: the same kernel the dynamics use."""
        p = np.zeros(NP)
        self.pack(p)
        return _coefficients_vec(
            np.radians(np.atleast_1d(np.asarray(alpha_deg, float))), p, self.table_array()
        )


_GLIDER_W_LB = 10_000.0
_GLIDER_WS_PSF = 22.7

VEHICLES: dict[str, Vehicle] = {
    "etkin-glider": Vehicle(
        "etkin-glider",
        mass_kg=_GLIDER_W_LB * LBF_N / G0_MPS2,
        area_m2=_GLIDER_W_LB / _GLIDER_WS_PSF * FT_M**2,
        aero_mode=AERO_NEWTONIAN_DELTA,
        cd=0.03,
        nose_radius_m=2.0 * FT_M,
        emissivity=0.8,
        heatsink_area_m2=2.2 * 40.9,
        alpha_min_deg=10.0,
        alpha_max_deg=90.0,
        bank_max_deg=80.0,
        default_alpha_deg=63.0,
    ),
    "capsule": Vehicle(
        "capsule",
        mass_kg=5_560.0,
        area_m2=math.pi * 3.91**2 / 4,
        aero_mode=AERO_TABLE,
        aero_table=((0.0, 0.0, 1.60), (10.0, 0.20, 1.50), (20.0, 0.39, 1.30), (30.0, 0.52, 1.05)),
        nose_radius_m=4.69,
        emissivity=0.85,
        heatsink_area_m2=34.0,
        alpha_min_deg=0.0,
        alpha_max_deg=30.0,
        bank_max_deg=180.0,
        alpha_rate_dps=2.0,
        alpha_accel_dps2=2.0,
        default_alpha_deg=20.0,
        steering="bank_only",
    ),
    "ballistic": Vehicle(
        "ballistic",
        mass_kg=1_000.0,
        area_m2=1.0,
        aero_mode=AERO_CONSTANT,
        cl=0.0,
        cd=1.0,
        nose_radius_m=0.5,
        heatsink_area_m2=3.0,
        alpha_min_deg=0.0,
        alpha_max_deg=0.0,
        bank_max_deg=0.0,
    ),
}
