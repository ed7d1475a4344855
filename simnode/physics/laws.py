"""The bank laws the compiled loop flies itself (P_BANK_LAW on): the predictor-
corrector's bank profile, linear in speed, and the altitude-rate limit feedback that
guards the load and heat-rate limits on it (guidance_node/fnpeg.py sets the rows'
parameters; `integrate.advance` calls `law_bank` every step).

Here, in the physics package, because the kernels inline them: their sources are in
the hash that names the kernel cache (simnode/sources.py).
"""

from __future__ import annotations

import math

from numba import njit

from simnode.physics.atmosphere import density
from simnode.physics.constants import G0_MPS2
from simnode.physics.dynamics import forces
from simnode.physics.layout import (
    P_BANK_MAX,
    P_LAW_NMAX,
    P_LAW_QMAX,
    P_LAW_SIG0,
    P_LAW_SIGF,
    P_LAW_SIGN,
    P_LAW_TAU,
    P_LAW_TAUH,
    P_LAW_V0,
    P_LAW_VF,
    P_RADIUS,
    X_VX,
    X_VY,
    X_VZ,
)


@njit(cache=True)
def bank_law(x, p):
    """The bank (rad) of the linear-in-speed profile (P_BANK_LAW = BANK_LAW_LINEAR) at
    state x: sign · clip(σ0 + (σf − σ0)(V0 − V)/(V0 − Vf), 0, bank max)."""
    v = math.sqrt(x[X_VX] * x[X_VX] + x[X_VY] * x[X_VY] + x[X_VZ] * x[X_VZ])
    s0, sf, v0, vf = p[P_LAW_SIG0], p[P_LAW_SIGF], p[P_LAW_V0], p[P_LAW_VF]
    dv = v0 - vf
    u = (v0 - v) / dv if dv != 0.0 else 0.0
    m = min(max(s0 + (sf - s0) * u, 0.0), p[P_BANK_MAX])
    return m if p[P_LAW_SIGN] >= 0.0 else -m


@njit(cache=True)
def limit_feedback(x, alpha, bank, attached, p, lnrho, aero):
    """The bank (rad) of the altitude-rate limit feedback: `bank` (the profile's) lifted
    toward lift up when the altitude rate is under the reference that holds the load
    factor at P_LAW_NMAX (the heat rate at P_LAW_QMAX).

    With ρ ∝ exp(−h/H), n ∝ ρ V² and q ∝ √ρ V³ on a path, ṅ/n = −ḣ/H − 2D/V and
    q̇/q = −ḣ/(2H) − 3D/V (V̇ ≈ −D). Asking ṅ/n ≤ (n_max − n)/(n τ), the load
    approaching its limit no faster than with time constant τ and arriving with
    ṅ = 0, is asking ḣ ≥ ḣ_ref = −H (2D/V + (n_max − n)/(n τ)) (likewise for q).
    Far from the limit ḣ_ref is very negative and the law does nothing; on the limit
    ḣ_ref = −2HD/V, the descent rate that keeps n constant as the vehicle slows. Under
    it, cos σ is raised by (ḣ_ref − ḣ)/(τ_h L/m): the vertical lift that closes the
    ḣ error in τ_h (ḧ responds to (L/m) cos σ). This is the altitude-rate feedback of
    drag-tracking entry guidance (Shuttle: L/D command = reference + ḣ error gain;
    Apollo: the constant-drag and up-control phases), turned into a constraint guard
    as in FNPEG's path-constraint enforcement. H is the local scale height of the
    model's atmosphere (ρ at h and h + 500 m); n, D, L from the model at x with the
    actual α (the row's density factor: the predictor's estimate)."""
    f = forces(x, alpha, bank, attached, p, lnrho, aero)
    rho, q, l_m, d_m = f[6], f[8], f[9], f[10]
    if not (rho > 0.0 and l_m > 0.0):
        return bank
    r = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    v = math.sqrt(x[X_VX] * x[X_VX] + x[X_VY] * x[X_VY] + x[X_VZ] * x[X_VZ])
    hdot = (x[0] * x[X_VX] + x[1] * x[X_VY] + x[2] * x[X_VZ]) / r
    rho2 = density(r - p[P_RADIUS] + 500.0, p, lnrho)
    if not (0.0 < rho2 < rho) or v <= 0.0:
        return bank
    H = 500.0 / math.log(rho / rho2)
    n = math.sqrt(f[3] * f[3] + f[4] * f[4] + f[5] * f[5]) / G0_MPS2
    tau = p[P_LAW_TAU]
    ref = -1.0e30
    if p[P_LAW_NMAX] > 0.0 and n > 0.0:
        ref = -H * (2.0 * d_m / v + (p[P_LAW_NMAX] - n) / (n * tau))
    if p[P_LAW_QMAX] > 0.0 and q > 0.0:
        ref = max(ref, -2.0 * H * (3.0 * d_m / v + (p[P_LAW_QMAX] - q) / (q * tau)))
    if hdot >= ref:
        return bank
    c = math.cos(bank) + (ref - hdot) / (p[P_LAW_TAUH] * l_m)
    m = 0.0 if c >= 1.0 else math.acos(max(c, -1.0))
    m = min(m, p[P_BANK_MAX])
    return m if p[P_LAW_SIGN] >= 0.0 else -m


@njit(cache=True)
def law_bank(x, alpha, attached, p, lnrho, aero):
    """The bank command (rad) of the law rows (P_BANK_LAW on): the profile, then the
    limit feedback when a limit is set for it."""
    b = bank_law(x, p)
    if p[P_LAW_NMAX] > 0.0 or p[P_LAW_QMAX] > 0.0:
        b = limit_feedback(x, alpha, b, attached, p, lnrho, aero)
    return b
