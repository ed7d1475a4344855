"""Vacuum orbits: perigee of a state, the time of a coast down to an altitude, and the
coast from a deorbit burn to the entry interface.

Lecture Fig. 19: a vehicle in a circular orbit fires a retro-rocket; errors in
the impulse's size and direction become range errors. The coast is flown
with the same kernel (atmosphere off, the entry interface as the end
condition), so that rotation and gravity are treated exactly as in entry.
"""

from __future__ import annotations

import math

import numpy as np

from simnode.physics import samebits
from simnode.physics.atmosphere import VACUUM
from simnode.physics.frames import from_flight, to_flight
from simnode.physics.integrate import propagate_batch
from simnode.physics.layout import K_ENTERED, K_OUTCOME, OUT_LANDED, P_OMEGA


def inertial_velocity(x6, omega):
    """Planet-fixed velocity + Ω×r (Ω along z)."""
    r, v = np.asarray(x6[:3]), np.asarray(x6[3:6])
    return v + np.cross([0.0, 0.0, omega], r)


def perigee_alt_m(x6, model) -> float:
    """Keplerian perigee altitude of the state (inertial velocity), ∞ if hyperbolic and outbound."""
    omega = model.params()[P_OMEGA]
    r = np.asarray(x6[:3], float)
    v = inertial_velocity(x6, omega)
    mu = model.planet.mu_m3ps2
    rn = samebits.norm3(r)
    h = np.cross(r, v)
    e_vec = np.cross(v, h) / mu - r / rn
    e = samebits.norm3(e_vec)
    energy = 0.5 * float(samebits.dot(v, v)) - mu / rn
    p = float(samebits.dot(h, h)) / mu
    rp = p / (1.0 + e)
    if energy >= 0.0 and samebits.dot(r, v) >= 0.0:
        return math.inf
    return rp - model.planet.radius_m


def coast_to_interface(
    model, orbit_alt_m, lat_deg, lon_deg, heading_deg, dv_mps, pitch_deg, dt_s: float = 1.0
):
    """Entry state at the interface after a retro burn from a circular orbit.

    The burn point is on a circular orbit of the given inertial heading. The
    impulse dv points against the inertial velocity, tilted by pitch_deg
    toward the planet (positive pitch: part of it pushes the vehicle down).
    Returns (alt_m, lat_deg, lon_deg, speed_mps, fpa_deg, heading_deg)
    planet-relative, or None if the orbit never reaches the interface.
    """

    pl = model.planet
    p = model.params()
    omega = p[P_OMEGA]
    r0 = pl.radius_m + orbit_alt_m
    vc = math.sqrt(pl.mu_m3ps2 / r0)
    unit = from_flight(orbit_alt_m, lat_deg, lon_deg, 1.0, 0.0, heading_deg, pl.radius_m)
    r = unit[:3]
    that = unit[3:6]
    up = r / samebits.norm3(r)
    pt = math.radians(pitch_deg)
    v_in = vc * that + dv_mps * (-math.cos(pt) * that - math.sin(pt) * up)
    v_rel = v_in - np.cross([0.0, 0.0, omega], r)

    coast = model.with_(
        atmosphere=VACUUM,
        end_alt_m=model.ei_alt_m,
        end_speed_mps=0.0,
        t_max_s=3 * 2 * math.pi * math.sqrt(math.pow(r0, 3) / pl.mu_m3ps2),
    )
    x, a, c, k = coast.initial(
        orbit_alt_m, lat_deg, lon_deg, 1.0, 0.0, heading_deg, 0.0, 0.0, attached=False
    )
    x[:3], x[3:6] = r, v_rel
    k[K_ENTERED] = 1.0
    X, A, C, K = (np.array([x]), np.array([a]), np.array([c]), np.array([k]))
    propagate_batch(X, A, C, K, np.array([coast.params()]), coast.lnrho, coast.aero, dt_s, 10**7)
    if K[0, K_OUTCOME] != OUT_LANDED:
        return None
    alt, lat, lon, v, fpa, hdg = to_flight(X[0], pl.radius_m)
    return (alt, math.degrees(lat), math.degrees(lon), v, math.degrees(fpa), math.degrees(hdg))


def coast_time_s(x6, model, alt_m: float) -> float | None:
    """Time (s) a vacuum coast from state x6 (planet-fixed) takes to come down to
    altitude alt_m, math.inf if it never does; None where there is no closed form
    (gravity "constant"). Inverse-square gravity: Kepler's equation on the conic
    (inertial velocity); gravity "none": the straight line."""
    if model.gravity == "constant":
        return None
    omega = model.params()[P_OMEGA]
    r = np.asarray(x6[:3], float)
    v = inertial_velocity(x6, omega)
    rt = model.planet.radius_m + alt_m
    r0 = samebits.norm3(r)
    if r0 <= rt:
        return 0.0
    rv = float(samebits.dot(r, v))
    v2 = float(samebits.dot(v, v))
    if model.gravity == "none":
        disc = rv * rv - v2 * (r0 * r0 - rt * rt)
        if v2 == 0.0 or disc < 0.0 or rv >= 0.0:
            return math.inf
        return (-rv - math.sqrt(disc)) / v2
    mu = model.planet.mu_m3ps2
    energy = 0.5 * v2 - mu / r0
    hv = np.cross(r, v)
    h2 = float(samebits.dot(hv, hv))
    e = math.sqrt(max(0.0, 1.0 + 2.0 * energy * h2 / mu**2))
    p = h2 / mu
    if p / (1.0 + e) >= rt or e == 0.0:  # the perigee is above alt_m
        return math.inf
    if energy < 0.0:  # ellipse: eccentric anomaly E
        a = -mu / (2.0 * energy)
        n = math.sqrt(mu / math.pow(a, 3))
        e0 = math.acos(min(1.0, max(-1.0, (1.0 - r0 / a) / e)))
        if rv < 0.0:
            e0 = 2.0 * math.pi - e0  # inbound: past the apoapsis
        e1 = 2.0 * math.pi - math.acos(min(1.0, max(-1.0, (1.0 - rt / a) / e)))
        return ((e1 - e * math.sin(e1)) - (e0 - e * math.sin(e0))) / n
    if rv >= 0.0:  # hyperbola (or parabola), outbound
        return math.inf
    a = mu / (2.0 * max(energy, 1e-300))  # hyperbolic anomaly F < 0 inbound
    n = math.sqrt(mu / math.pow(a, 3))
    f0 = -math.acosh(max(1.0, (1.0 + r0 / a) / e))
    f1 = -math.acosh(max(1.0, (1.0 + rt / a) / e))
    return ((e * math.sinh(f1) - f1) - (e * math.sinh(f0) - f0)) / n
