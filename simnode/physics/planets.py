"""Planets of the lecture (Fig. 1): size, gravity, spin, entry interface.

Radius and μ are IAU/NASA fact-sheet values; their circular speeds at the
surface reproduce the lecture's Fig. 1 table (Venus 16,300, Earth 17,700,
Mars 8,000, Jupiter 95,500 mph) to within 1.5 %
(tests/validation/test_lecture_entry.py, `test_lecture_fig1_circular_and_escape_speeds`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simnode.physics.constants import FT_M


@dataclass(frozen=True)
class Planet:
    name: str
    radius_m: float
    mu_m3ps2: float
    omega_radps: float  # sidereal spin rate (negative: retrograde)
    entry_interface_m: float  # default start of entry / skip-out boundary
    lecture_circular_mph: float  # lecture Fig. 1
    lecture_escape_mph: float
    sutton_graves_k: float  # Sutton & Graves (1971) constant for its gas, SI

    @property
    def surface_gravity_mps2(self) -> float:
        return self.mu_m3ps2 / self.radius_m**2

    def circular_speed_mps(self, alt_m: float = 0.0) -> float:
        return math.sqrt(self.mu_m3ps2 / (self.radius_m + alt_m))

    def escape_speed_mps(self, alt_m: float = 0.0) -> float:
        return math.sqrt(2.0 * self.mu_m3ps2 / (self.radius_m + alt_m))


# Sutton-Graves k: 1.7415e-4 for air, 1.9027e-4 for CO2 (Mars, Venus);
# 0.6556e-4 for the H2/He of Jupiter (Sutton & Graves 1971, Table II, SI units).
PLANETS: dict[str, Planet] = {
    "venus": Planet(
        "venus", 6_051_800.0, 3.24859e14, -2.99237e-7, 200_000.0, 16_300.0, 23_000.0, 1.9027e-4
    ),
    "earth": Planet(
        "earth",
        6_371_000.0,
        3.986004418e14,
        7.2921159e-5,
        400_000.0 * FT_M,
        17_700.0,
        25_000.0,
        1.7415e-4,
    ),
    "mars": Planet(
        "mars", 3_389_500.0, 4.282837e13, 7.088218e-5, 125_000.0, 8_000.0, 11_400.0, 1.9027e-4
    ),
    "jupiter": Planet(
        "jupiter",
        69_911_000.0,
        1.26686534e17,
        1.75853e-4,
        450_000.0,
        95_500.0,
        135_000.0,
        0.6556e-4,
    ),
}
