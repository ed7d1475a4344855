"""Aerodynamic heating of the vehicle.

- Stagnation-point convective heat rate, Sutton & Graves (NASA TR R-376, 1971):
  q = k sqrt(ρ / Rn) V³ (W/m², SI; k = 1.7415e-4 for air). The lecture: heat
  rate goes as √ρ and V³, and inversely as √(nose radius).
- Radiation-equilibrium wall temperature: ε σ T⁴ = q (lecture Figs. 17, 26).
- Heat-sink transient (lecture Fig. 27): a fraction of the vehicle's mass
  (the lecture: 50 %, specific heat of steel) absorbs the heat that is not
  radiated away, m_s c dT/dt = q_avg A − ε σ T⁴ A, where q_avg is the mean
  heat rate over the heated area A, taken as a fixed fraction of the
  stagnation value.
- Heat load Q = ∫ q dt (J/m², stagnation point).
"""

from __future__ import annotations

import math

from numba import njit

from simnode.physics.constants import SIGMA_SB
from simnode.physics.layout import P_EMISS, P_HS_AREA, P_HS_MCP, P_HS_QFRAC, P_K_SG, P_NOSE_R


@njit(cache=True, inline="always")
def stagnation_heat_rate(rho, v, p):
    """Sutton-Graves q (W/m²) at density rho (kg/m³) and air-relative speed v (m/s)."""
    if rho <= 0.0:
        return 0.0
    return p[P_K_SG] * math.sqrt(rho / p[P_NOSE_R]) * v * v * v


@njit(cache=True)
def radiation_equilibrium_temp(q, p):
    """T (K) with ε σ T⁴ = q."""
    if q <= 0.0:
        return 0.0
    return (q / (p[P_EMISS] * SIGMA_SB)) ** 0.25


@njit(cache=True, inline="always")
def heatsink_temp_rate(q, t_sink, p):
    """dT/dt (K/s) of the heat sink: (q_avg A − ε σ T⁴ A) / (m_s c)."""
    a = p[P_HS_AREA]
    return (p[P_HS_QFRAC] * q * a - p[P_EMISS] * SIGMA_SB * t_sink**4 * a) / p[P_HS_MCP]
