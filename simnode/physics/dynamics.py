"""3-DOF point-mass entry dynamics over a spherical, optionally rotating planet.

The equations are those of Vinh, Busemann & Culp (1980, ch. 2), written in the planet-fixed Cartesian
frame to avoid their singularities at the poles and at γ = ±90°:

    dr/dt = v
    dv/dt = g(r) + (L + D)/m − 2 Ω×v − Ω×(Ω×r)

with D = ½ ρ Va² (CD S + CD_db S_db) along −Va (air-relative velocity),
L = ½ ρ Va² CL S normal to Va, rotated by the bank angle σ about Va from the
vertical plane (σ > 0 turns right). Winds are horizontal and fixed to the
planet. With Ω = 0, σ = 0, no wind this is exactly the planar system of the
lecture's Fig. 5. `vinh_rates` gives the spherical form for cross-checks.

Gravity: inverse-square μ/r², constant μ/R², or none (the lecture's
flat-planet, no-gravity approximations of Figs. 6 and 9).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from simnode.physics.aero import coefficients
from simnode.physics.atmosphere import density
from simnode.physics.constants import G0_MPS2
from simnode.physics.frames import local_basis, to_flight
from simnode.physics.heating import (
    heatsink_temp_rate,
    radiation_equilibrium_temp,
    stagnation_heat_rate,
)
from simnode.physics.layout import (
    GRAV_CONSTANT,
    GRAV_INVERSE_SQUARE,
    NO,
    O_ALT,
    O_FPA,
    O_HEADING,
    O_LAT,
    O_LIFT_RESID,
    O_LOAD,
    O_LON,
    O_Q,
    O_QDYN,
    O_QLOAD,
    O_RHO,
    O_SPEED,
    O_TRAD,
    O_TS,
    O_VR,
    P_AREA,
    P_DB_CDA,
    P_DB_MASS,
    P_G_CONST,
    P_GRAV_MODE,
    P_MASS,
    P_MU,
    P_OMEGA,
    P_RADIUS,
    P_WIND_E,
    P_WIND_N,
    X_Q,
    X_TS,
)


@njit(cache=True)
def forces(x, alpha, bank, attached, p, lnrho, aero):
    """Accelerations (m/s²) and heating terms at state x under attitude (α, σ).

    Returns (gx, gy, gz, ax, ay, az, rho, va, q_stag, lift_over_m, drag_over_m):
    gravity, aerodynamic acceleration, density, air speed, stagnation heat
    rate, and the magnitudes L/m, D/m.
    """
    cl, cd = coefficients(alpha, p, aero)
    return _forces(x, cl, cd, math.cos(bank), math.sin(bank), attached, p, lnrho)


@njit(cache=True, inline="always")
def _forces(x, cl, cd, cos_bank, sin_bank, attached, p, lnrho):
    """`forces` with the attitude already turned into CL, CD, cos σ, sin σ: the
    integrator holds the attitude over a step and evaluates these once."""
    rx, ry, rz, vx, vy, vz = x[0], x[1], x[2], x[3], x[4], x[5]
    r2 = rx * rx + ry * ry + rz * rz
    r = math.sqrt(r2)
    h = r - p[P_RADIUS]
    mode = p[P_GRAV_MODE]
    if mode == GRAV_INVERSE_SQUARE:
        gm = p[P_MU] / (r2 * r)
        gx, gy, gz = -gm * rx, -gm * ry, -gm * rz
    elif mode == GRAV_CONSTANT:
        gm = p[P_G_CONST] / r
        gx, gy, gz = -gm * rx, -gm * ry, -gm * rz
    else:
        gx, gy, gz = 0.0, 0.0, 0.0

    rho = density(h, p, lnrho)
    we, wn = p[P_WIND_E], p[P_WIND_N]
    if we != 0.0 or wn != 0.0:
        ux, uy, uz, ex, ey, ez, nx, ny, nz = local_basis(rx, ry, rz)
        wax = vx - (we * ex + wn * nx)
        way = vy - (we * ey + wn * ny)
        waz = vz - (we * ez + wn * nz)
    else:  # the east and north vectors are only needed for a wind
        ux, uy, uz = rx / r, ry / r, rz / r
        wax, way, waz = vx, vy, vz
    va = math.sqrt(wax * wax + way * way + waz * waz)
    if rho <= 0.0 or va <= 0.0:
        return gx, gy, gz, 0.0, 0.0, 0.0, rho, va, 0.0, 0.0, 0.0

    mass = p[P_MASS] + attached * p[P_DB_MASS]
    qbar = 0.5 * rho * va * va
    d_m = qbar * (cd * p[P_AREA] + attached * p[P_DB_CDA]) / mass
    l_m = qbar * cl * p[P_AREA] / mass
    tx, ty, tz = wax / va, way / va, waz / va
    # lift reference: the local vertical projected normal to the air velocity
    c = ux * tx + uy * ty + uz * tz
    lx, ly, lz = ux - c * tx, uy - c * ty, uz - c * tz
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    if ln < 1e-9:  # vertical flight: no vertical plane; take north as "up"
        ux, uy, uz, ex, ey, ez, nx, ny, nz = local_basis(rx, ry, rz)
        c = nx * tx + ny * ty + nz * tz
        lx, ly, lz = nx - c * tx, ny - c * ty, nz - c * tz
        ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    lx, ly, lz = lx / ln, ly / ln, lz / ln
    # right-hand side direction b = t × l (σ > 0 turns to the right)
    bx = ty * lz - tz * ly
    by = tz * lx - tx * lz
    bz = tx * ly - ty * lx
    ax = -d_m * tx + l_m * (cos_bank * lx + sin_bank * bx)
    ay = -d_m * ty + l_m * (cos_bank * ly + sin_bank * by)
    az = -d_m * tz + l_m * (cos_bank * lz + sin_bank * bz)
    q = stagnation_heat_rate(rho, va, p)
    return gx, gy, gz, ax, ay, az, rho, va, q, l_m, d_m


@njit(cache=True)
def deriv(x, alpha, bank, attached, p, lnrho, aero, dx):
    """dx/dt of state x under attitude (α, σ) and drag-body flag, into dx."""
    cl, cd = coefficients(alpha, p, aero)
    _deriv(x, cl, cd, math.cos(bank), math.sin(bank), attached, p, lnrho, dx)


@njit(cache=True, inline="always")
def _deriv(x, cl, cd, cos_bank, sin_bank, attached, p, lnrho, dx):
    f = _forces(x, cl, cd, cos_bank, sin_bank, attached, p, lnrho)
    _rates(x, f, p, dx)


@njit(cache=True, inline="always")
def _rates(x, f, p, dx):
    """dx/dt from the forces tuple f of `_forces`."""
    gx, gy, gz, ax, ay, az, rho, va, q, l_m, d_m = f
    w = p[P_OMEGA]
    rx, ry, vx, vy = x[0], x[1], x[3], x[4]
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    # Ω = (0, 0, w): −2Ω×v = (2w vy, −2w vx, 0); −Ω×(Ω×r) = (w² rx, w² ry, 0)
    dx[3] = gx + ax + 2.0 * w * vy + w * w * rx
    dx[4] = gy + ay - 2.0 * w * vx + w * w * ry
    dx[5] = gz + az
    dx[X_Q] = q
    dx[X_TS] = heatsink_temp_rate(q, x[X_TS], p)


@njit(cache=True, inline="always")
def _event_observables(x, f, cos_bank, p, o):
    """What the event functions and running peaks read, into o: altitude, speed,
    vertical speed, load, heat rate, heat-sink temperature, lift residual.

    The integrator fills this on every step, so it leaves out what only a
    display needs (latitude, longitude, heading, angles: asin and atan2).
    """
    gx, gy, gz, ax, ay, az, rho, va, q, l_m, d_m = f
    rx, ry, rz, vx, vy, vz = x[0], x[1], x[2], x[3], x[4], x[5]
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    v = math.sqrt(vx * vx + vy * vy + vz * vz)
    vr = (rx * vx + ry * vy + rz * vz) / r
    o[O_ALT] = r - p[P_RADIUS]
    o[O_SPEED] = v
    o[O_VR] = vr
    o[O_LOAD] = math.sqrt(ax * ax + ay * ay + az * az) / G0_MPS2
    o[O_Q] = q
    o[O_TS] = x[X_TS]
    o[O_QLOAD] = x[X_Q]
    o[O_RHO] = rho
    o[O_QDYN] = 0.5 * rho * va * va
    # lift-equation residual (L/m) cos σ − (g − V²/r) cos γ: zero on an equilibrium glide
    cos_fpa = math.sqrt(max(0.0, 1.0 - (vr / v) ** 2)) if v > 0.0 else 1.0
    g = math.sqrt(gx * gx + gy * gy + gz * gz)
    o[O_LIFT_RESID] = l_m * cos_bank - (g - v * v / r) * cos_fpa


@njit(cache=True, inline="always")
def deriv_observe(x, cl, cd, cos_bank, sin_bank, attached, p, lnrho, dx, o):
    """dx/dt and the event observables from one evaluation of the forces."""
    f = _forces(x, cl, cd, cos_bank, sin_bank, attached, p, lnrho)
    _rates(x, f, p, dx)
    _event_observables(x, f, cos_bank, p, o)


# the same as a call, for the cold paths (a jettison inside a step); py_func: the plain
# function (with NUMBA_DISABLE_JIT=1 njit returns it as it is)
deriv_observe_held = njit(cache=True)(getattr(deriv_observe, "py_func", deriv_observe))


@njit(cache=True)
def observe_held(x, cl, cd, cos_bank, sin_bank, attached, p, lnrho, o):
    """The event observables of state x into o, the attitude held as (CL, CD, cos σ,
    sin σ). A call, not inlined: for the cold paths (event location, a trajectory's
    last step), so that each of them does not get a copy of the forces."""
    _event_observables(
        x, _forces(x, cl, cd, cos_bank, sin_bank, attached, p, lnrho), cos_bank, p, o
    )


@njit(cache=True)
def observe_events(x, alpha, bank, attached, p, lnrho, aero, o):
    """The event observables (see `_event_observables`) of state x into o."""
    cl, cd = coefficients(alpha, p, aero)
    observe_held(x, cl, cd, math.cos(bank), math.sin(bank), attached, p, lnrho, o)


@njit(cache=True)
def observe(x, alpha, bank, attached, p, lnrho, aero, o):
    """Every derived quantity of state x into o (layout O_*): what sim/state publishes."""
    observe_events(x, alpha, bank, attached, p, lnrho, aero, o)
    alt, lat, lon, v, fpa, hdg = to_flight(x, p[P_RADIUS])
    o[O_LAT] = lat
    o[O_LON] = lon
    o[O_FPA] = fpa
    o[O_HEADING] = hdg
    o[O_TRAD] = radiation_equilibrium_temp(o[O_Q], p)


@njit(cache=True)
def _deriv_batch(X, U, P, lnrho, aero, DX):
    for i in range(X.shape[0]):
        deriv(X[i], U[i, 0], U[i, 1], U[i, 2], P[i], lnrho, aero, DX[i])


@njit(cache=True)
def _observe_batch(X, U, P, lnrho, aero, O):
    for i in range(X.shape[0]):
        observe(X[i], U[i, 0], U[i, 1], U[i, 2], P[i], lnrho, aero, O[i])


def derivatives(X, U, P, lnrho, aero):
    """Batched dx/dt: X (N, NX), U (N, 3) = (α rad, σ rad, attached), P (N, NP)."""
    X = np.atleast_2d(np.asarray(X, float))
    DX = np.empty_like(X)
    _deriv_batch(X, np.atleast_2d(np.asarray(U, float)), np.atleast_2d(P), lnrho, aero, DX)
    return DX


def observables(X, U, P, lnrho, aero):
    X = np.atleast_2d(np.asarray(X, float))
    O = np.empty((X.shape[0], NO))
    _observe_batch(X, np.atleast_2d(np.asarray(U, float)), np.atleast_2d(P), lnrho, aero, O)
    return O


def vinh_rates(r, lon, lat, v, fpa, hdg, lift_over_m, drag_over_m, bank, mu, omega):
    """Vinh's spherical equations (entry-physics.md), for cross-checking `deriv`.

    Returns (dr, dlon, dlat, dV, dγ, dψ) in SI/radians per second, inverse-square gravity.
    """
    g = mu / r**2
    cg, sg = math.cos(fpa), math.sin(fpa)
    cp, sp = math.cos(hdg), math.sin(hdg)
    cl, sl = math.cos(lat), math.sin(lat)
    dr = v * sg
    dlon = v * cg * sp / (r * cl)
    dlat = v * cg * cp / r
    dv = -drag_over_m - g * sg + omega**2 * r * cl * (sg * cl - cg * sl * cp)
    dfpa = (
        lift_over_m * math.cos(bank)
        - (g - v * v / r) * cg
        + 2 * omega * v * cl * sp
        + omega**2 * r * cl * (cg * cl + sg * cp * sl)
    ) / v
    dhdg = (
        lift_over_m * math.sin(bank) / cg
        + v * v / r * cg * sp * math.tan(lat)
        - 2 * omega * v * (math.tan(fpa) * cp * cl - sl)
        + omega**2 * r * sp * sl * cl / cg
    ) / v
    return dr, dlon, dlat, dv, dfpa, dhdg
