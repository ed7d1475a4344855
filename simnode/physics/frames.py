"""Conversions between the planet-fixed Cartesian state and the flight variables.

Spherical planet, geocentric latitude. Flight-path angle γ positive up (the
lecture's γ is measured below the horizon: its 3° entry is γ = −3° here),
heading ψ from north, clockwise. Speed is planet-relative.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from simnode.physics import samebits


@njit(cache=True)
def local_basis(rx, ry, rz):
    """Unit vectors up, east, north at position r (east = north at the poles' limit)."""
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    ux, uy, uz = rx / r, ry / r, rz / r
    rxy = math.sqrt(rx * rx + ry * ry)
    if rxy > 1e-9 * r:
        ex, ey, ez = -ry / rxy, rx / rxy, 0.0
    else:  # on the axis: any east will do; take the one of longitude 0
        ex, ey, ez = 0.0, 1.0, 0.0
    nx = uy * ez - uz * ey
    ny = uz * ex - ux * ez
    nz = ux * ey - uy * ex
    return ux, uy, uz, ex, ey, ez, nx, ny, nz


@njit(cache=True)
def to_flight(x, radius):
    """(alt_m, lat_rad, lon_rad, speed_mps, fpa_rad, heading_rad) of state x."""
    rx, ry, rz, vx, vy, vz = x[0], x[1], x[2], x[3], x[4], x[5]
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    lat = math.asin(max(-1.0, min(1.0, rz / r)))
    lon = math.atan2(ry, rx)
    ux, uy, uz, ex, ey, ez, nx, ny, nz = local_basis(rx, ry, rz)
    v = math.sqrt(vx * vx + vy * vy + vz * vz)
    vu = vx * ux + vy * uy + vz * uz
    ve = vx * ex + vy * ey + vz * ez
    vn = vx * nx + vy * ny + vz * nz
    fpa = math.asin(max(-1.0, min(1.0, vu / v))) if v > 0.0 else 0.0
    heading = math.atan2(ve, vn)
    if heading < 0.0:
        heading += 2.0 * math.pi
    return r - radius, lat, lon, v, fpa, heading


def from_flight(alt_m, lat_deg, lon_deg, speed_mps, fpa_deg, heading_deg, radius_m):
    """Planet-fixed position and velocity (6,) from flight variables (degrees)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    g, psi = math.radians(fpa_deg), math.radians(heading_deg)
    r = radius_m + alt_m
    up = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
    east = np.array([-math.sin(lon), math.cos(lon), 0.0])
    north = np.cross(up, east)
    v = speed_mps * (
        math.sin(g) * up + math.cos(g) * (math.cos(psi) * north + math.sin(psi) * east)
    )
    return np.concatenate([r * up, v])


def great_circle_m(lat1_deg, lon1_deg, lat2_deg, lon2_deg, radius_m):
    """Great-circle distance (haversine), arrays welcome; plain floats take a
    math-only path (the sim node calls this twice per tick: numpy on scalars
    costs ~5 µs a call)."""
    if all(isinstance(v, (float, int)) for v in (lat1_deg, lon1_deg, lat2_deg, lon2_deg)):
        la1, la2 = math.radians(lat1_deg), math.radians(lat2_deg)
        dlon = math.radians(lon2_deg - lon1_deg)
        a = math.sin((la2 - la1) / 2) ** 2 + math.cos(la1) * math.cos(la2) * math.sin(dlon / 2) ** 2
        return 2.0 * radius_m * math.asin(math.sqrt(min(max(a, 0.0), 1.0)))
    la1, la2 = np.radians(lat1_deg), np.radians(lat2_deg)
    dlat = la2 - la1
    dlon = np.radians(np.asarray(lon2_deg) - np.asarray(lon1_deg))
    a = np.sin(dlat / 2) ** 2 + np.cos(la1) * np.cos(la2) * np.sin(dlon / 2) ** 2
    return 2.0 * radius_m * samebits.asin(np.sqrt(np.clip(a, 0.0, 1.0)))
