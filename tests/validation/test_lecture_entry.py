"""The lecture's analytic results that no figure tabulates: the Allen-Eggers peak
on the flat no-gravity planet (Fig. 6) and the speed at the first bottom (Fig. 9).
The figures' own values are held by tests/validation/test_lecture_figures.py, through the
check functions `reentry figures` draws (reentry/figures/).

Each test names its source and states its tolerance and why.
"""

import math

import numpy as np
import pytest

from reentry.figures.models import (
    BALLISTIC,
    V_CIRC_EARTH_MPS,
    allen_eggers_peak_g,
    flat_model,
    fly_one,
)
from simnode.physics.integrate import SCRATCH_SHAPE, W_OS, advance
from simnode.physics.layout import K_DIP_FOUND, K_NEV, K_PEAK_LOAD, O_SPEED


@pytest.mark.parametrize("gamma", [90.0, 45.0, 10.0, 3.0])
def test_allen_eggers_peak_deceleration_flat_no_gravity(gamma):
    """Constant γ, no gravity (Fig. 6): the numerical peak matches β V² sinγ / 2e.

    Tolerance 0.05 %: the solution is exact for these equations; what is left
    is the RK4 error at 0.01 s, the parabolic peak interpolation, and the
    start at 400,000 ft instead of infinity (a factor exp(-βy_E) ≈ 5e-8)."""
    m = flat_model(vehicle=BALLISTIC, end_alt_m=0.0, end_speed_mps=100.0)
    _, k = fly_one(m, V_CIRC_EARTH_MPS, -gamma)
    expect = allen_eggers_peak_g("earth", V_CIRC_EARTH_MPS, gamma)
    assert k[K_PEAK_LOAD] == pytest.approx(expect, rel=5e-4)


@pytest.mark.parametrize("alpha", [63.0, 43.7, 31.0])
def test_lecture_fig9_speed_at_first_bottom(alpha):
    """Fig. 9: V_b = V_E exp(−γ_E / (L/D)), exact in the flat no-gravity limit
    (dV/dγ = V D/L): 1e-5 relative (RK4 + event location)."""
    m = flat_model()
    x, a, c, k = m.initial(m.ei_alt_m, 0, 0, 7900.0, -3.0, 90.0, alpha, 0.0)
    p = m.params()
    ev = np.zeros((8, 3))
    w = np.empty(SCRATCH_SHAPE)
    # step until the first-dip event, then read the located state
    while k[K_DIP_FOUND] == 0:
        k[K_NEV] = 0
        advance(x, a, c, k, p, m.lnrho, m.aero, 0.01, 1, ev, w)
    cl = 2 * math.sin(math.radians(alpha)) ** 2 * math.cos(math.radians(alpha))
    cd = 0.03 + 2 * math.sin(math.radians(alpha)) ** 3
    v_b = w[W_OS][O_SPEED]  # the observables at the located dip
    assert v_b == pytest.approx(7900.0 * math.exp(-math.radians(3.0) / (cl / cd)), rel=1e-5)
