"""Aerodynamics (lecture Fig. 13) and heating (Sutton-Graves, radiation
equilibrium, heat sink) through the compiled kernels."""

import math

import numpy as np
import pytest

from simnode.physics.constants import FT_M, SIGMA_SB, SLUG_KG
from simnode.physics.heating import (
    heatsink_temp_rate,
    radiation_equilibrium_temp,
    stagnation_heat_rate,
)
from simnode.physics.layout import NP, P_EMISS, P_HS_AREA, P_HS_MCP, P_HS_QFRAC, P_K_SG, P_NOSE_R
from simnode.physics.vehicles import VEHICLES


@pytest.mark.parametrize(
    "alpha,ld,cl",
    [
        (90.0, 0.00, 0.00),
        (63.0, 0.50, 0.72),
        (43.7, 1.00, 0.69),
        (31.0, 1.50, 0.45),
        (20.0, 2.00, 0.22),
    ],
)
def test_fig13_table(alpha, ld, cl):
    """Fig. 13's table, printed to two decimals: ±0.011 on CL and L/D (±0.03 on L/D at 20°,
    where L/D is steep in α: 2 sin²α cosα / (0.03 + 2 sin³α))."""
    g = VEHICLES["etkin-glider"]
    c_l, c_d = g.coefficients([alpha])
    assert c_l[0] == pytest.approx(cl, abs=0.011)
    assert c_l[0] / c_d[0] == pytest.approx(ld, abs=0.03 if alpha == 20.0 else 0.011)


def test_glider_lift_loading_is_one_ft2_per_slug_at_63deg():
    """Lecture: at α = 63°, W/S = 22.7 psf gives CL S/m ≈ 1 ft²/slug (2 %)."""
    g = VEHICLES["etkin-glider"]
    cl, _ = g.coefficients([63.0])
    assert cl[0] * g.area_m2 / g.mass_kg / (FT_M**2 / SLUG_KG) == pytest.approx(1.0, rel=0.025)


def test_capsule_trim_lift_to_drag():
    c = VEHICLES["capsule"]
    cl, cd = c.coefficients([20.0])
    assert cl[0] / cd[0] == pytest.approx(0.30, abs=0.005)
    # the table is interpolated linearly and held beyond its ends
    cl2, _ = c.coefficients([15.0, 45.0, -5.0])
    assert cl2[0] == pytest.approx(0.295) and cl2[1] == pytest.approx(0.52) and cl2[2] == 0.0


def _p(nose_r=0.61):
    p = np.zeros(NP)
    p[P_K_SG], p[P_NOSE_R], p[P_EMISS] = 1.7415e-4, nose_r, 0.8
    p[P_HS_MCP], p[P_HS_AREA], p[P_HS_QFRAC] = 1e6, 90.0, 0.01
    return p


def test_sutton_graves_scaling():
    """q = k √(ρ/Rn) V³: √ρ, V³ and 1/√Rn (the lecture's footnote), exactly."""
    p = _p()
    q = stagnation_heat_rate(1e-4, 7000.0, p)
    assert q == pytest.approx(1.7415e-4 * math.sqrt(1e-4 / 0.61) * 7000.0**3, rel=1e-14)
    assert stagnation_heat_rate(4e-4, 7000.0, p) == pytest.approx(2 * q, rel=1e-14)
    assert stagnation_heat_rate(1e-4, 14000.0, p) == pytest.approx(8 * q, rel=1e-14)
    assert stagnation_heat_rate(1e-4, 7000.0, _p(nose_r=4 * 0.61)) == pytest.approx(q / 2)
    assert stagnation_heat_rate(0.0, 7000.0, p) == 0.0


def test_radiation_equilibrium_and_heat_sink_balance():
    p = _p()
    q = 5e5
    t = radiation_equilibrium_temp(q, p)
    assert 0.8 * SIGMA_SB * t**4 == pytest.approx(q, rel=1e-12)
    # the heat sink at the temperature where it radiates its mean input stops warming
    t_eq = (0.01 * q / (0.8 * SIGMA_SB)) ** 0.25
    assert abs(heatsink_temp_rate(q, t_eq, p)) < 1e-9
    # cold: all the mean input goes into m c dT/dt
    assert heatsink_temp_rate(q, 0.0, p) == pytest.approx(0.01 * q * 90.0 / 1e6, rel=1e-12)
