"""Vehicle aerodynamics: lift and drag coefficients against angle of attack.

- Newtonian delta wing of the lecture, Fig. 13 (simplified Newtonian flow on a
  flat-bottomed delta at high α): CL = 2 sin²α cos α, CD = CD0 + 2 sin³α,
  CD0 = 0.03. Its table: α = 90, 63, 43.7, 31, 20° give L/D = 0, 0.5, 1, 1.5, 2.
- A table (α, CL, CD), linear between points and held beyond its ends: the
  capsule and custom vehicles.
- Constant CL, CD (ballistic body, custom).
Coefficients refer to the vehicle's reference area S.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from simnode.physics.layout import (
    AERO_CONSTANT,
    AERO_NEWTONIAN_DELTA,
    P_AERO_MODE,
    P_CD_CONST,
    P_CL_CONST,
)


@njit(cache=True)
def coefficients(alpha, p, tab):
    """(CL, CD) at α (rad). tab: array (n, 3) of α (rad), CL, CD."""
    mode = p[P_AERO_MODE]
    if mode == AERO_NEWTONIAN_DELTA:
        s = math.sin(alpha)
        return 2.0 * s * s * math.cos(alpha), p[P_CD_CONST] + 2.0 * s * s * s
    if mode == AERO_CONSTANT:
        return p[P_CL_CONST], p[P_CD_CONST]
    n = tab.shape[0]
    if alpha <= tab[0, 0]:
        return tab[0, 1], tab[0, 2]
    if alpha >= tab[n - 1, 0]:
        return tab[n - 1, 1], tab[n - 1, 2]
    i = 0
    while tab[i + 1, 0] < alpha:
        i += 1
    f = (alpha - tab[i, 0]) / (tab[i + 1, 0] - tab[i, 0])
    return (
        tab[i, 1] + f * (tab[i + 1, 1] - tab[i, 1]),
        tab[i, 2] + f * (tab[i + 1, 2] - tab[i, 2]),
    )


@njit(cache=True)
def _coefficients_vec(alpha, p, tab):
    cl = np.empty(alpha.shape[0])
    cd = np.empty(alpha.shape[0])
    for i in range(alpha.shape[0]):
        cl[i], cd[i] = coefficients(alpha[i], p, tab)
    return cl, cd


def newtonian_delta(alpha_rad, cd0: float = 0.03):
    """Fig. 13 coefficients for an array of α (rad), in plain numpy (for tables, plots)."""
    s = np.sin(alpha_rad)
    return 2.0 * s**2 * np.cos(alpha_rad), cd0 + 2.0 * s * s * s
