"""Atmospheres: the U.S. Standard Atmosphere 1976 against its published table,
and the exponential presets against the lecture's numbers."""

import math

import numpy as np
import pytest

from simnode.physics import atmosphere as atm
from simnode.physics.constants import FT_M

# U.S. Standard Atmosphere 1976 (NOAA/NASA/USAF, 1976), Table I: geometric
# altitude (m) -> density (kg/m³).
US1976_PUBLISHED = {
    0: 1.2250,
    1_000: 1.1117,
    5_000: 0.73643,
    11_000: 0.36480,
    80_000: 1.8458e-5,
    86_000: 6.958e-6,
    90_000: 3.416e-6,
    100_000: 5.604e-7,
    110_000: 9.708e-8,
    120_000: 2.222e-8,
    150_000: 2.076e-9,
    200_000: 2.541e-10,
    300_000: 1.916e-11,
    500_000: 5.215e-13,
    1_000_000: 3.561e-15,
}


# The layer bases, defined at geopotential heights H (m); z = r0 H / (r0 - H).
US1976_BASES_GEOPOTENTIAL = {
    20_000: 0.088035,
    32_000: 0.013225,
    47_000: 1.4275e-3,
    51_000: 8.6160e-4,
    71_000: 6.4211e-5,
}
R0_M = 6_356_766.0


@pytest.mark.parametrize("h_geop", sorted(US1976_BASES_GEOPOTENTIAL))
def test_us1976_layer_bases(h_geop):
    """The standard's own layer-base densities (5 figures): 0.1 %. At a base
    the lapse rate jumps, ln ρ has a kink there, and the linear interpolation
    between the 250 m grid points next to it is off by up to 0.07 %."""
    z = R0_M * h_geop / (R0_M - h_geop)
    assert atm.us1976().density(z)[0] == pytest.approx(US1976_BASES_GEOPOTENTIAL[h_geop], rel=1e-3)


@pytest.mark.parametrize("alt", sorted(US1976_PUBLISHED))
def test_us1976_against_published_table(alt):
    """Below 86 km the 1976 model is closed-form hydrostatics: 0.05 % (the
    table prints 5 figures). 86-120 km, where entry happens: 1 %. Above,
    the generating package's diffusion integration departs from the printed
    table by up to 6 % at 300-500 km (air there is 1e-11 of sea level and
    does nothing to an entry): 8 %."""
    rho = atm.us1976().density(alt)[0]
    ref = US1976_PUBLISHED[alt]
    tol = 5e-4 if alt <= 86_000 else (1e-2 if alt <= 120_000 else 8e-2)
    assert rho == pytest.approx(ref, rel=tol)


def test_us1976_between_table_points_is_smooth():
    """ln ρ is interpolated linearly on a 250 m grid: between grid points the
    density is within 0.01 % of the exponential through its neighbours and
    strictly decreasing with altitude."""
    a = atm.us1976()
    h = np.linspace(0.0, 200_000.0, 20_001)
    rho = a.density(h)
    assert np.all(np.diff(rho) < 0)
    mid = a.density([125.0])[0]
    assert mid == pytest.approx(math.sqrt(a.density([0.0])[0] * a.density([250.0])[0]), rel=1e-12)


def test_exponential_presets_follow_the_law():
    a = atm.preset("earth", "etkin1961")
    assert a.rho0_kgpm3 == pytest.approx(1.2250, rel=1e-3)  # 0.002377 slug/ft³
    assert a.scale_height_m / FT_M == pytest.approx(23_900, rel=1e-9)
    h = np.array([0.0, 10_000.0, 50_000.0])
    assert np.allclose(a.density(h), a.rho0_kgpm3 * np.exp(-h / a.scale_height_m), rtol=1e-14)
    # Fig. 8 β ratios
    for planet, ratio in atm.LECTURE_BETA_RATIO.items():
        b = atm.preset(planet, "etkin1961")
        assert a.scale_height_m / b.scale_height_m == pytest.approx(ratio, rel=1e-12)
    mars = atm.preset("mars", "modern")
    assert mars.rho0_kgpm3 == 0.020 and mars.scale_height_m == pytest.approx(11_100)
    # the 1961 Mars is far denser at the surface than the modern one
    assert atm.preset("mars", "etkin1961").rho0_kgpm3 > 4 * mars.rho0_kgpm3


def test_us1976_is_earth_only():
    with pytest.raises(ValueError):
        atm.preset("mars", "us1976")
