"""The lecture's family of transition paths (UTIA, Figs. 23-27): the drag body that
makes an entry from orbit meet the equilibrium glide.

"For each pair of entry angle and match-point angle a unique value of the L/D ratio
is required": the transition is flown towing a drag body (the lift unchanged, the
drag raised), and at the match point M, where lift plus centrifugal force comes down
to weight as the path levels off, the speed, altitude and flight-path angle are those
of the equilibrium glide; the body goes there (jettison "glide_match") and the glide
goes on at the vehicle's own L/D.

On the equilibrium glide, L/m = g − V²/r and, differentiating it along the path
(ρ ∝ exp(−βh), dV/dt = −D/m), sin γ = −2g / (β V² (L/D)): the glide's angle at M's
speed and altitude, with the clean vehicle's L/D. The body's CD × S is the root of
γ_M − γ_glide, found on a log-spaced batch of sizes and refined by batches of
bisection, every trajectory through the very kernel the sim steps.
"""

from __future__ import annotations

import math

import numpy as np

from simnode.physics import samebits
from simnode.physics.integrate import fly_rows
from simnode.physics.layout import K_ATTACHED, K_MATCH_ALT, K_MATCH_SPEED, K_MATCH_VR, P_DB_CDA

SIZE_RANGE_M2 = (1e-2, 1e5)  # CD × S tried, m²
BATCH = 24
ROUNDS = 4  # each narrows the bracket 23-fold: 1e7 over 24^4 → 3e-6 of the ratio
# the sizing's step: the match point is located inside the step, and 0.5 s keeps the
# 96 flights of a sizing to a few tenths of a second
SIZING_DT_S = 0.5


class NoMatch(ValueError):
    """No drag body makes this transition meet the glide."""


def glide_fpa_rad(model, alt_m: float, speed_mps: float, ld: float) -> float:
    """The equilibrium glide's flight-path angle at this altitude and speed (negative)."""
    g = model.planet.mu_m3ps2 / (model.planet.radius_m + alt_m) ** 2
    h = 50.0
    rho_lo, rho_hi = (float(model.atmosphere.density(a)[0]) for a in (alt_m - h, alt_m + h))
    beta = math.log(rho_lo / rho_hi) / (2 * h)  # the local −d ln ρ / dh
    return -math.asin(min(1.0, 2.0 * g / (beta * speed_mps**2 * ld)))


def _mismatch(model, row, sizes, dt, ld):
    """γ_M − γ_glide (rad) of each size; NaN where the path has no match point."""
    P = np.tile(model.params(), (len(sizes), 1))
    P[:, P_DB_CDA] = sizes
    _, _, K = fly_rows(model, [row] * len(sizes), dt, params=P)
    out = np.full(len(sizes), np.nan)
    for i, k in enumerate(K):
        if k[K_ATTACHED] == 0.0 and k[K_MATCH_SPEED] > 0.0:
            fpa = math.asin(max(-1.0, min(1.0, k[K_MATCH_VR] / k[K_MATCH_SPEED])))
            out[i] = fpa - glide_fpa_rad(model, k[K_MATCH_ALT], k[K_MATCH_SPEED], ld)
    return out


def glide_match_cd_area(model, row, alpha_deg: float, dt: float = SIZING_DT_S) -> float:
    """The drag body's CD × S (m²) whose transition from `row` (the start, flown at
    α, with the model's drag body of jettison "glide_match") meets the glide at M.

    A light body leaves the path climbing at M (it skips on), a heavy one still
    diving; the root is where it levels off at the glide's angle."""
    cl, cd = (float(c[0]) for c in model.vehicle.coefficients(alpha_deg))
    ld = cl / cd
    if ld <= 0.0:
        raise NoMatch(f"the vehicle has no lift at α {alpha_deg:g}°: there is no glide to meet")
    lo, hi = (math.log(s) for s in SIZE_RANGE_M2)
    for _ in range(ROUNDS):
        sizes = samebits.exp(np.linspace(lo, hi, BATCH))
        d = _mismatch(model, row, sizes, dt, ld)
        # climbing at M (d > 0) for light bodies, diving (d < 0) for heavy ones
        i = next((j for j in range(BATCH - 1) if d[j] > 0.0 and d[j + 1] <= 0.0), None)
        if i is None:
            raise NoMatch(
                f"from this start no drag body from {SIZE_RANGE_M2[0]:g} to "
                f"{SIZE_RANGE_M2[1]:g} m² (CD × S) makes the path level off into the "
                f"equilibrium glide of L/D {ld:.2f}"
            )
        lo, hi = math.log(sizes[i]), math.log(sizes[i + 1])
    return float(math.exp(0.5 * (lo + hi)))
