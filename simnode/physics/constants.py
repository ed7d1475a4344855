"""Physical constants and the unit conversions used at the display edge.

SI everywhere inside; the lecture's imperial figures (ft, mph, slug, psf, °R)
are converted here and only here.
"""

import math

G0_MPS2 = 9.80665  # standard gravity: load factor is in Earth-surface g
SIGMA_SB = 5.670374419e-8  # Stefan-Boltzmann, W/(m² K⁴)

FT_M = 0.3048
MILE_M = 1609.344
MPH_MPS = MILE_M / 3600.0
SLUG_KG = 14.5939029
LBF_N = 4.4482216152605
SLUGPFT3_KGPM3 = SLUG_KG / math.pow(FT_M, 3)


def rankine_to_k(t_r: float) -> float:
    return t_r * 5.0 / 9.0


def k_to_f(t_k: float) -> float:
    return t_k * 9.0 / 5.0 - 459.67
