"""The footprint: where constant trims (α, σ) land from the current state (Figs. 21-22).

Wingrove & Coate's display (NASA TN D-787, the lecture's Fig. 22): a grid of
constant trims, α across the vehicle's range × σ across ±bank_max (at most
±90° by default, see `grid_axes`), each flown
by the predictor to the end of entry; the landing points drawn as contour
lines of constant α and constant σ over the map, the destination marked, the
reachable area outlined.

Valid trims are those that land (end of entry) without skipping out and
without exceeding the load or the heating limit. Every grid edge between a
valid and an invalid trim is bisected `refine` times (default once) toward
the invalid end, and SKIP_EDGE_REFINE times more when that end skips out (or
nearly), keeping the last valid trim: an edge point where the limit
or the skip-out begins. The reachable area is the union of each grid cell's
valid part — its valid corners and edge points (marching squares), mapped
to the map through their landing points and fanned into triangles — and of
the valid contour segments (a row of valid trims whose neighbours all break
a limit still lands where it lands: a thin strip). The map from (α, σ) to
the landing point folds (σ and −σ mirror each other; near the skip-out
boundary the range grows and turns back), so the outline is not the image
of the grid's outer ring: it is traced on a raster of the union
(`resolution` pixels across, contourpy), simplified to a pixel, specks of
fewer than 6 pixels dropped, and returned as one polygon of [lat, lon] (the
largest outer ring; `boundaries` has every outer ring). `destination_inside`
is exact for the union of the cells' triangles (not the traced outline).

Its edges, as the lecture's Fig. 21:

- short range: the steepest paths that still keep within the load factor or
  the heat-rate limit: high α (most drag, L/D → 0) and large bank; the trims
  beyond are flagged over_load_limit / over_heat_limit. Boundary for
  acceleration or heating limit.
- long range: σ = 0 at the α of maximum L/D, as long as that path does not
  skip out; for a vehicle whose best L/D skips out of this entry (the glider
  at α ≈ 20° from 3°), the trims just short of the skip-out boundary: the
  overshoot side of the corridor. Trim for maximum L/D.
- sides: the largest bank, σ = ±bank_max, at moderate α: the maximum
  manoeuvre boundary. Turning to the right (σ > 0) lands to the right of the
  ground track.

`edges` names the four extreme valid trims (shortest, longest, leftmost,
rightmost along and across the current ground track) and what bounds each
in the grid (load_limit, heat_limit, skip_out, bank_limit, alpha_min,
alpha_max). Longitudes of the trims are in [-180, 180]; those of the
boundary, contours and edges are unwrapped around the middle of the
landing points, so that the polygon is continuous across ±180.

A body with no lift at any α it can fly (`has_lift`: its coefficients, not
its name; the ballistic body) lands where it lands whatever its bank, and α
changes only its drag: its footprint is one trim, the current α at σ = 0,
and its landing point. It has no area: `boundary` and `boundaries` are
empty, `edges` name that one point (limited_by `no_lift`) if it is valid,
and `destination_inside` says whether the destination lies within
POINT_INSIDE_TOL_M of it (and the trim is valid). The same rule decides
`destination_inside` for any footprint of a single trim (a 1 × 1 grid).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from guidance_node.predictor import Prediction, Predictor, _get, current_trim, initial_state
from simnode.physics import samebits
from simnode.physics.frames import great_circle_m

# --------------------------------------------------------------------------- geometry


def unwrap_lon(lon_deg, lon0_deg):
    """Longitudes within ±180° of lon0 (continuous around it)."""
    return lon0_deg + (np.asarray(lon_deg, float) - lon0_deg + 180.0) % 360.0 - 180.0


def _unit(lat_deg, lon_deg):
    la, lo = np.radians(lat_deg), np.radians(lon_deg)
    return np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)


class TrackFrame:
    """Along-track / cross-track coordinates (m) relative to the great circle through
    a position with a heading (the vehicle's ground track now). Cross-track is
    positive to the right of the track (where σ > 0 turns)."""

    def __init__(self, lat_deg: float, lon_deg: float, heading_deg: float, radius_m: float):
        self.radius_m = radius_m
        self.p0 = _unit(lat_deg, lon_deg)
        la, lo, h = math.radians(lat_deg), math.radians(lon_deg), math.radians(heading_deg)
        east = np.array([-math.sin(lo), math.cos(lo), 0.0])
        north = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
        self.t0 = math.cos(h) * north + math.sin(h) * east
        self.n = np.cross(self.p0, self.t0)  # left of the track

    @classmethod
    def of_state(cls, state, radius_m: float) -> "TrackFrame":
        return cls(
            float(_get(state, "lat_deg")),
            float(_get(state, "lon_deg")),
            float(_get(state, "heading_deg")),
            radius_m,
        )

    def coords(self, lat_deg, lon_deg):
        """(along, cross) in m; along from −45° to 315° of arc ahead (an entry may fly more
        than halfway round the planet)."""
        q = _unit(lat_deg, lon_deg)
        ang = samebits.atan2(samebits.dot(q, self.t0), samebits.dot(q, self.p0))
        along = self.radius_m * ((ang + 0.25 * math.pi) % (2.0 * math.pi) - 0.25 * math.pi)
        cross = -self.radius_m * samebits.asin(np.clip(samebits.dot(q, self.n), -1.0, 1.0))
        return along, cross

    def point(self, along_m, cross_m):
        """(lat_deg, lon_deg) of track coordinates: the inverse of `coords`."""
        a = np.asarray(along_m, float) / self.radius_m
        c = np.asarray(cross_m, float) / self.radius_m
        on = np.cos(a)[..., None] * self.p0 + np.sin(a)[..., None] * self.t0
        q = np.cos(c)[..., None] * on - np.sin(c)[..., None] * self.n
        lat = np.degrees(samebits.asin(np.clip(q[..., 2], -1.0, 1.0)))
        lon = np.degrees(samebits.atan2(q[..., 1], q[..., 0]))
        return lat, lon


def east_north_m(lat_deg, lon_deg, lat0_deg, lon0_deg, radius_m):
    """Local east/north offsets (m) of points from (lat0, lon0): small-distance residuals."""
    dlon = (np.asarray(lon_deg, float) - lon0_deg + 180.0) % 360.0 - 180.0
    e = radius_m * math.cos(math.radians(lat0_deg)) * np.radians(dlon)
    n = radius_m * np.radians(np.asarray(lat_deg, float) - lat0_deg)
    return e, n


def _tri_contains(tris, pt, eps=1e-12):
    """Which triangles (T, 3, 2) contain point pt (2,) (edges included)."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]

    def cross(o, p, q):
        return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (p[..., 1] - o[..., 1]) * (
            q[..., 0] - o[..., 0]
        )

    area = cross(a, b, c)
    d1, d2, d3 = cross(a, b, pt), cross(b, c, pt), cross(c, a, pt)
    s = np.sign(area)
    tol = eps * np.abs(area)
    return (np.abs(area) > 0) & (d1 * s >= -tol) & (d2 * s >= -tol) & (d3 * s >= -tol)


def _strips(segs, width):
    """Two triangles per segment (S, 2, 2): a strip `width` wide around it."""
    p, q = segs[:, 0], segs[:, 1]
    d = q - p
    L = np.hypot(d[:, 0], d[:, 1])
    L[L == 0] = 1.0
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / L[:, None] * (0.5 * width)
    a, b, c, e = p + nrm, q + nrm, q - nrm, p - nrm
    return np.concatenate([np.stack([a, b, c], axis=1), np.stack([a, c, e], axis=1)])


@njit(cache=True)
def _fill_triangles(mask, tris, lo, pix, xs, ys):
    """Set the pixels of mask (ny, nx) whose centres (xs, ys) lie in any triangle of tris
    (T, 3, 2), edges included to 1e-9 of the triangle's area; degenerate ones skipped."""
    ny, nx = mask.shape
    for t in range(tris.shape[0]):
        x0, y0 = tris[t, 0, 0], tris[t, 0, 1]
        x1, y1 = tris[t, 1, 0], tris[t, 1, 1]
        x2, y2 = tris[t, 2, 0], tris[t, 2, 1]
        area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        if area == 0.0:
            continue
        i0 = max(int(math.floor((min(x0, x1, x2) - lo[0]) / pix - 0.5)), 0)
        j0 = max(int(math.floor((min(y0, y1, y2) - lo[1]) / pix - 0.5)), 0)
        i1 = min(int(math.ceil((max(x0, x1, x2) - lo[0]) / pix - 0.5)) + 1, nx)
        j1 = min(int(math.ceil((max(y0, y1, y2) - lo[1]) / pix - 0.5)) + 1, ny)
        s = 1.0 if area > 0 else -1.0
        tol = -1e-9 * abs(area)
        for j in range(j0, j1):
            y = ys[j]
            for i in range(i0, i1):
                x = xs[i]
                if (
                    s * ((x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)) >= tol
                    and s * ((x2 - x1) * (y - y1) - (y2 - y1) * (x - x1)) >= tol
                    and s * ((x0 - x2) * (y - y2) - (y0 - y2) * (x - x2)) >= tol
                ):
                    mask[j, i] = True


def _rasterize(tris, res, segs=None):
    """Boolean raster of the union of triangles (T, 3, 2) and of strips 1.5 pixels wide
    around segments (S, 2, 2); and its pixel-centre axes."""
    pts = np.concatenate(
        [tris.reshape(-1, 2)] + ([segs.reshape(-1, 2)] if segs is not None and len(segs) else [])
    )
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pix = max(float(np.max(hi - lo)), 1e-9) / res
    if segs is not None and len(segs):
        tris = np.concatenate([tris.reshape(-1, 3, 2), _strips(segs, 1.5 * pix)])
    lo = lo - 2.5 * pix
    nx, ny = np.ceil((hi - lo) / pix).astype(int) + 3
    xs = lo[0] + (np.arange(nx) + 0.5) * pix
    ys = lo[1] + (np.arange(ny) + 0.5) * pix
    mask = np.zeros((ny, nx), bool)
    _fill_triangles(mask, np.ascontiguousarray(tris, dtype=np.float64), lo, pix, xs, ys)
    return mask, xs, ys, pix


def _rdp(pts, eps):
    """Ramer-Douglas-Peucker simplification of an open polyline (n, 2)."""
    if len(pts) < 3:
        return pts
    return pts[_rdp_keep(np.ascontiguousarray(pts, dtype=np.float64), float(eps))]


@njit(cache=True)
def _rdp_keep(pts, eps):
    """Which points of the polyline RDP keeps: the ends, and recursively the farthest
    point from the chord while it is farther than eps (the first of equals)."""
    n = pts.shape[0]
    keep = np.zeros(n, np.bool_)
    keep[0] = keep[n - 1] = True
    stack = [(0, n - 1)]
    while len(stack) > 0:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        ax, ay = pts[i, 0], pts[i, 1]
        abx, aby = pts[j, 0] - ax, pts[j, 1] - ay
        L = math.hypot(abx, aby)
        best, k = -1.0, -1
        for m in range(i + 1, j):
            sx, sy = pts[m, 0] - ax, pts[m, 1] - ay
            d = math.hypot(sx, sy) if L == 0.0 else abs(abx * sy - aby * sx) / L
            if d > best:
                best, k = d, m
        if best > eps:
            keep[k] = True
            stack.append((i, k))
            stack.append((k, j))
    return keep


def _shoelace(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def outer_rings(tris, res=400, segs=None, min_px=6.0, eps_px=1.0):
    """Outer rings (list of (n, 2), counter-clockwise, not closed) of the union of
    triangles (T, 3, 2) and thin strips around segments (S, 2, 2), largest first."""
    if len(tris) == 0 and (segs is None or len(segs) == 0):
        return []
    # imported here: 0.13 s of a guidance node's start, before its first footprint
    import contourpy

    mask, xs, ys, pix = _rasterize(np.asarray(tris, float).reshape(-1, 3, 2), res, segs)
    gen = contourpy.contour_generator(
        x=xs, y=ys, z=mask.astype(float), line_type=contourpy.LineType.Separate
    )
    rings = []
    for line in gen.lines(0.5):
        a = _shoelace(line)
        if len(line) < 4 or abs(a) < min_px * pix * pix:
            continue  # specks: slivers thinner than the raster
        rings.append((a, line))
    if not rings:
        return []
    # contourpy orients outer rings and holes oppositely: the largest is outer
    big_sign = math.copysign(1.0, max(rings, key=lambda r: abs(r[0]))[0])
    out = []
    for a, line in sorted(rings, key=lambda r: -abs(r[0])):
        if a * big_sign <= 0:
            continue  # a hole
        ring = line if a > 0 else line[::-1]
        closed = np.allclose(ring[0], ring[-1])
        body = ring[:-1] if closed else ring
        # simplify: split at the farthest point from the start so both halves are open
        k = int(np.argmax(np.hypot(*(body - body[0]).T)))
        eps = eps_px * pix
        simp = np.vstack(
            [_rdp(body[: k + 1], eps)[:-1], _rdp(np.vstack([body[k:], body[:1]]), eps)[:-1]]
        )
        out.append(simp)
    return out


def point_in_polygon(pt, poly) -> bool:
    """Even-odd rule; poly (n, 2) without the closing vertex."""
    x, y = pt
    px, py = poly[:, 0], poly[:, 1]
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    cond = (py > y) != (qy > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = px + (y - py) * (qx - px) / (qy - py)
    return bool(np.count_nonzero(cond & (x < xint)) % 2)


def nearest_on_polygon(pt, poly):
    """The point of the polygon's outline (n, 2) nearest to pt, plane coordinates."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    ab = b - a
    L2 = np.sum(ab * ab, axis=1)
    t = np.where(L2 > 0, np.sum((pt - a) * ab, axis=1) / np.where(L2 > 0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[:, None] * ab
    d = np.hypot(*(q - pt).T)
    return q[int(np.argmin(d))]


class MapPlane:
    """Lat/lon to a plane for the geometry: u = (lon − lon0) cos(lat0), v = lat − lat0
    (degrees, lon unwrapped around lon0). Polygons drawn straight in lat/lon stay
    straight here, so inside tests agree with the map."""

    def __init__(self, lat0_deg: float, lon0_deg: float):
        self.lat0, self.lon0 = lat0_deg, lon0_deg
        self.c = max(math.cos(math.radians(lat0_deg)), 0.05)

    def to(self, lat_deg, lon_deg):
        lat = np.asarray(lat_deg, float)
        lon = unwrap_lon(lon_deg, self.lon0)
        return np.stack([(lon - self.lon0) * self.c, lat - self.lat0], axis=-1)

    def back(self, uv):
        uv = np.asarray(uv, float)
        return uv[..., 1] + self.lat0, uv[..., 0] / self.c + self.lon0  # lat, lon (unwrapped)


# --------------------------------------------------------------------------- the footprint


@dataclass(frozen=True, kw_only=True)
class Footprint:
    alphas_deg: np.ndarray  # grid axes
    banks_deg: np.ndarray
    grid: Prediction  # n_alpha × n_bank rows, α-major
    current: dict  # the current trim's prediction (Prediction.row)
    current_trim: tuple[float, float]
    boundary: list[list[float]]  # [[lat, lon], ...] of the largest outer ring
    boundaries: list[list[list[float]]]
    contours_alpha: list[dict]  # {"alpha_deg": a, "lines": [[[lat, lon], ...], ...]}
    contours_bank: list[dict]  # {"bank_deg": s, "lines": [...]}
    edges: dict  # short / long / left / right extreme valid trims
    edge_trims: list[dict]  # the refined trims at the edges of validity
    destination: tuple[float, float] | None
    destination_inside: bool | None
    density_factor: float
    trajectories: int
    compute_ms: float
    plane: MapPlane = field(repr=False)
    frame: TrackFrame = field(repr=False)
    cells: np.ndarray = field(repr=False)  # valid triangles (T, 3, 2) in plane coordinates
    cell_trims: np.ndarray = field(repr=False)  # their corners' (α, σ) (T, 3, 2)
    has_lift: bool = True  # False: one trim, one landing point (`has_lift`)
    bank_only: bool = False  # one α, |σ| flown with reversals (`bank_only_footprint`)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.alphas_deg), len(self.banks_deg)

    def trims(self) -> list[dict]:
        return [self.grid.row(i) for i in range(len(self.grid))]

    def to_dict(self) -> dict:
        return {
            "alphas_deg": [float(a) for a in self.alphas_deg],
            "banks_deg": [float(b) for b in self.banks_deg],
            "trims": self.trims(),
            "boundary": self.boundary,
            "boundaries": self.boundaries,
            "contours": {"alpha": self.contours_alpha, "bank": self.contours_bank},
            "edges": self.edges,
            "edge_trims": self.edge_trims,
            "destination": list(self.destination) if self.destination else None,
            "destination_inside": self.destination_inside,
            "has_lift": self.has_lift,
            "bank_only": self.bank_only,
            "current": self.current,
            "density_factor": self.density_factor,
            "trajectories": self.trajectories,
            "compute_ms": self.compute_ms,
        }


DEFAULT_BANK_SPAN_DEG = 90.0
# Bisections beyond `refine` of the grid edges toward a skip-out: the long-range edge of a
# glider (the lecture's overshoot side) lies between grid rows 10° of α apart, where the
# range grows fastest; with one bisection the α = 10° row of etkin-glider-earth, valid at
# |σ| ≥ 27° between skip-outs, drew two strips a pixel wide; with three, the lobes they
# bound (out to 14,000 km downrange) are filled. 32 more trajectories from the start.
SKIP_EDGE_REFINE = 2
# a footprint of one landing point "holds" a destination this close to it: the
# steering's default reachable tolerance (`steer(tol_m=100)`), twice the 50 m bound on the
# 2 s predictor's landing error against DOP853 (tests/validation/test_convergence.py)
POINT_INSIDE_TOL_M = 100.0
_LIFT_SAMPLES = 181  # α samples of `has_lift` across the vehicle's range
# |L/D| at or below this is no lift: it moves a landing by ~L/D × the range, a hundredth of
# a millimetre over 10,000 km (and it absorbs cos 90° = 6e-17 in the Newtonian delta's CL)
_NO_LIFT_LD = 1e-9


def has_lift(vehicle) -> bool:
    """Whether the vehicle makes lift (|CL| > _NO_LIFT_LD × CD) at some α of its range,
    from its own coefficients: at α_min, α_max, every aero-table point between them (a
    table is linear between its points, so that is exact for it) and _LIFT_SAMPLES
    evenly spaced (the Newtonian delta's CL, analytic, vanishes only at isolated α)."""
    a0, a1 = vehicle.alpha_min_deg, vehicle.alpha_max_deg
    pts = [np.linspace(a0, a1, _LIFT_SAMPLES) if a1 > a0 else np.array([a0])]
    if vehicle.aero_table:
        tab = np.array([r[0] for r in vehicle.aero_table], float)
        pts.append(tab[(tab > a0) & (tab < a1)])
    cl, cd = vehicle.coefficients(np.concatenate(pts))
    return bool(np.any(np.abs(cl) > _NO_LIFT_LD * np.abs(cd)))


def held_alpha(predictor: Predictor, state, fixed_alpha_deg: float | None = None) -> float:
    """The α a bank-steered answer (and a bank-only footprint) holds: the one given, else
    the scenario's trim for a vehicle steered in bank only (so that a pilot's α error is
    not handed back to him as the recommendation), else the current trim's."""
    if fixed_alpha_deg is not None:
        return fixed_alpha_deg
    sc = predictor.scenario
    if sc is not None and predictor.vehicle.steering_mode == "bank_only":
        return float(sc.alpha_deg)
    return current_trim(state)[0]


def grid_axes(
    vehicle,
    n_alpha: int,
    n_bank: int,
    bank_span_deg: float | None = None,
    alpha_deg: float | None = None,
):
    """α across the vehicle's range; σ across ±bank_max, at most ±90° unless
    bank_span_deg says otherwise (up to ±bank_max).

    Beyond ±90° the lift points down: such a trim flies steeper and lands shorter
    than the trim for L/D = 0 (α = 90° for the glider, 0° for the capsule), which
    is already the short-range side of the lecture's Fig. 22, and harder on the
    load limit; for a vehicle that can roll all the way (the capsule, bank_max
    180°) ±90° also keeps the 13 columns where the valid trims are.

    A vehicle without lift (`has_lift`) gets the one trim (alpha_deg, 0): bank
    does nothing without lift, so the rest of the grid would be copies of one
    landing point. alpha_deg: the α it flies (default α_min), within its range."""
    a0, a1 = vehicle.alpha_min_deg, vehicle.alpha_max_deg
    if not has_lift(vehicle):
        a = a0 if alpha_deg is None else min(max(float(alpha_deg), a0), a1)
        return np.array([a]), np.array([0.0])
    alphas = np.linspace(a0, a1, n_alpha) if a1 > a0 else np.array([a0])
    span = (
        min(vehicle.bank_max_deg, DEFAULT_BANK_SPAN_DEG)
        if bank_span_deg is None
        else min(bank_span_deg, vehicle.bank_max_deg)
    )
    banks = np.linspace(-span, span, n_bank) if span > 0 else np.array([0.0])
    return alphas, banks


def _reasons(grid: Prediction, k: int) -> list[str]:
    """Why grid trim k is not valid."""
    why = []
    if grid.skipped_out[k]:
        why.append("skip_out")
    if grid.over_load[k]:
        why.append("load_limit")
    if grid.over_heat[k]:
        why.append("heat_limit")
    if not grid.landed[k] and not grid.skipped_out[k]:
        why.append(grid.outcome_name(k))
    return why


def _limited_by(grid: Prediction, shape, i, j):
    """What bounds grid trim (i, j): its invalid neighbours' reasons, or the grid's edges."""
    na, nb = shape
    why = []
    for di, dj in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        ii, jj = i + di, j + dj
        if not (0 <= ii < na):
            why.append("alpha_min" if ii < 0 else "alpha_max")
            continue
        if not (0 <= jj < nb):
            why.append("bank_limit")
            continue
        k = ii * nb + jj
        if not grid.valid[k]:
            why += _reasons(grid, k)
    return sorted(set(why))


@dataclass(frozen=True, kw_only=True)
class _Edges:
    """The grid's edges between a valid and an invalid trim, each refined toward the
    invalid end: the last valid trim (lo) found there, and where it lands."""

    mixed: list[tuple[int, int]]  # (valid node, invalid node) per edge
    edge_of: dict  # frozenset of the two nodes → edge index
    lo_trims: np.ndarray  # (M, 2) the last valid (α, σ) on each edge
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    peak_load_g: np.ndarray
    trajectories: int  # flown by the refinement


def _grid_prediction(predictor, state, alphas, banks, cur, slew):
    """The grid's trims α-major and the current trim last, flown together: (all rows,
    the grid's rows, the current trim's row)."""
    trims = np.array([(a, b) for a in alphas for b in banks] + [cur])
    pred = predictor.predict(state, trims, slew=slew)
    n = len(alphas) * len(banks)
    grid = Prediction(
        **{
            k: (
                getattr(pred, k)[:n]
                if isinstance(getattr(pred, k), np.ndarray)
                else getattr(pred, k)
            )
            for k in pred.__dataclass_fields__
        }
    )
    return pred, grid, pred.row(n)


def _map_lon0(grid, ok, frame, state) -> float:
    """The longitude the outline and contours unwrap around: the landing point halfway
    along the footprint (which may span more than 180° of longitude), on the side of the
    vehicle it flies toward."""
    n = len(grid)
    sel = np.flatnonzero(ok) if ok.any() else np.arange(n)
    g_along = frame.coords(grid.lat_deg[sel], grid.lon_deg[sel])[0]
    mid_k = sel[np.argmin(np.abs(g_along - 0.5 * (g_along.min() + g_along.max())))]
    lon_v, hdg = float(_get(state, "lon_deg")), math.radians(float(_get(state, "heading_deg")))
    lon0 = float(unwrap_lon(grid.lon_deg[mid_k], lon_v))
    if math.sin(hdg) > 0.0 and lon0 < lon_v:  # eastward: east of the vehicle
        lon0 += 360.0
    elif math.sin(hdg) < 0.0 and lon0 > lon_v:  # westward: west of it
        lon0 -= 360.0
    return lon0


def _refine_edges(predictor, state, grid, ok, A2, na, nb, refine, slew, skip_refine=0) -> _Edges:
    """Every grid edge between a valid and an invalid trim, bisected `refine` times toward
    the invalid end, keeping the last valid trim (where the limit, the skip-out or ...
    begins); those whose invalid end skips out (or nearly), `skip_refine` times more."""
    mixed = []
    for i in range(na):
        for j in range(nb):
            for i2, j2 in ((i, j + 1), (i + 1, j)):
                if i2 < na and j2 < nb and ok[i * nb + j] != ok[i2 * nb + j2]:
                    a, b = i * nb + j, i2 * nb + j2
                    mixed.append((a, b) if ok[a] else (b, a))
    M = len(mixed)
    good_end = np.array([a for a, b in mixed], int)
    bad_end = np.array([b for a, b in mixed], int)
    lo_t = A2[good_end].astype(float).reshape(M, 2)
    hi_t = A2[bad_end].astype(float).reshape(M, 2)
    e_lat = grid.lat_deg[good_end].astype(float)
    e_lon = grid.lon_deg[good_end].astype(float)
    e_load = grid.peak_load_g[good_end].astype(float)
    n_traj = 0
    skips = np.flatnonzero(grid.skipped_out[bad_end] | grid.near_skip[bad_end])
    rounds = [np.arange(M)] * (refine if M else 0) + [skips] * (skip_refine if len(skips) else 0)
    for sel in rounds:
        mid = 0.5 * (lo_t[sel] + hi_t[sel])
        pm = predictor.predict(state, mid, slew=slew, stop_near_skip=True)
        n_traj += len(pm)
        good = pm.valid
        g, b = sel[good], sel[~good]
        lo_t[g], hi_t[b] = mid[good], mid[~good]
        e_lat[g], e_lon[g], e_load[g] = pm.lat_deg[good], pm.lon_deg[good], pm.peak_load_g[good]
    return _Edges(
        mixed=mixed,
        edge_of={frozenset(e): m for m, e in enumerate(mixed)},
        lo_trims=lo_t,
        lat_deg=e_lat,
        lon_deg=e_lon,
        peak_load_g=e_load,
        trajectories=n_traj,
    )


def _cell_triangles(ok, edge_of, P_uv, P_trim, na, nb):
    """Each cell's valid part (marching squares on the valid corners and the edge
    points), fanned into triangles: (T, 3, 2) in plane coordinates, and their trims.

    Around each cell (i, j) from its corner (i, j): a valid corner, then the edge
    point of the side that follows if that side is a refined edge; the polygon fanned
    from its first point. Cells in row-major order, each cell's triangles in fan order
    (the order the steering's start search meets them in)."""
    n = na * nb
    empty = np.zeros((0, 3, 2))
    if na < 2 or nb < 2:
        return empty, empty.copy()
    horiz = np.full((na, nb - 1), -1)  # the edge point of side (i, j)-(i, j+1), or -1
    vert = np.full((na - 1, nb), -1)  # of side (i, j)-(i+1, j)
    for key, m in edge_of.items():
        a, b = sorted(key)
        if b - a == 1:
            horiz[divmod(a, nb)] = n + m
        else:
            vert[divmod(a, nb)] = n + m
    node = np.arange(n).reshape(na, nb)
    okg = np.asarray(ok, bool).reshape(na, nb)

    def corner(sl):
        return np.where(okg[sl], node[sl], -1)

    c0, c1 = (slice(None, -1), slice(None, -1)), (slice(None, -1), slice(1, None))
    c2, c3 = (slice(1, None), slice(1, None)), (slice(1, None), slice(None, -1))
    seq = np.stack(
        [
            corner(c0),
            horiz[:-1, :],
            corner(c1),
            vert[:, 1:],
            corner(c2),
            horiz[1:, :],
            corner(c3),
            vert[:, :-1],
        ],
        axis=-1,
    ).reshape(-1, 8)
    have = seq >= 0
    poly = np.take_along_axis(seq, np.argsort(~have, axis=1, kind="stable"), axis=1)
    count = have.sum(axis=1)
    cells, fans = np.nonzero(count[:, None] > np.arange(2, 8)[None, :])  # fan k = fans + 1
    T = np.stack([poly[cells, 0], poly[cells, fans + 1], poly[cells, fans + 2]], axis=-1)
    return P_uv[T].astype(float), P_trim[T].astype(float)


def _contour_lines(ok, edge_of, P_lat, P_lonu, alphas, banks):
    """The lines of constant α and of constant σ: runs of valid trims along each α row
    and σ column, out to the edge points. Returns (α lines, σ lines, every segment as a
    pair of point indices)."""
    na, nb = len(alphas), len(banks)
    n = na * nb
    segs: list[tuple[int, int]] = []

    def runs(nodes):
        lines, curr = [], []
        for q, a in enumerate(nodes):
            if ok[a]:
                curr.append(a)
            if q + 1 < len(nodes):
                m = edge_of.get(frozenset((a, nodes[q + 1])))
                if m is not None:
                    if ok[a]:
                        curr.append(n + m)
                        lines.append(curr)
                        curr = []
                    else:
                        curr = [n + m]
        lines.append(curr)
        lines = [ln for ln in lines if len(ln) >= 2]
        for ln in lines:
            segs.extend(zip(ln, ln[1:]))
        return [[[float(P_lat[k]), float(P_lonu[k])] for k in ln] for ln in lines]

    contours_alpha = [
        {"alpha_deg": float(alphas[i]), "lines": runs([i * nb + j for j in range(nb)])}
        for i in range(na)
    ]
    contours_bank = [
        {"bank_deg": float(banks[j]), "lines": runs([i * nb + j for i in range(na)])}
        for j in range(nb)
    ]
    return contours_alpha, contours_bank, segs


def _outline(tris, segs, P_uv, plane, resolution) -> list[list[list[float]]]:
    """The outer rings (lat, lon) of the cells' valid parts and every valid contour
    segment (a valid row of trims whose neighbour row skips out or breaks a limit still
    lands where it lands), largest first."""
    seg_uv = P_uv[np.array(segs, int).reshape(-1, 2)] if segs else np.zeros((0, 2, 2))
    boundaries = []
    for r in outer_rings(tris, resolution, seg_uv):
        la, lo = plane.back(r)
        boundaries.append([[float(a), float(b)] for a, b in zip(la, lo)])
    return boundaries


def _extremes(grid, edges: _Edges, frame, P, shape, lift) -> dict:
    """The short, long, left and right extreme valid points (of `_Points` P), each with
    its trim, where it lands and what limits it."""
    out = {}
    P_trim, P_lat, P_lon, P_lonu, P_ok = P.trim, P.lat, P.lon, P.lonu, P.ok
    if not P_ok.any():
        return out
    na, nb = shape
    n = na * nb
    along, cross = frame.coords(P_lat, P_lon)
    idx = np.flatnonzero(P_ok)
    for name, k in (
        ("short", idx[np.argmin(along[idx])]),
        ("long", idx[np.argmax(along[idx])]),
        ("left", idx[np.argmin(cross[idx])]),
        ("right", idx[np.argmax(cross[idx])]),
    ):
        k = int(k)
        if not lift:
            why = ["no_lift"]
            load = float(grid.peak_load_g[k])
        elif k < n:
            i, j = divmod(k, nb)
            why = _limited_by(grid, (na, nb), i, j)
            load = float(grid.peak_load_g[k])
        else:
            why = _reasons(grid, edges.mixed[k - n][1])
            load = float(edges.peak_load_g[k - n])
        out[name] = {
            "alpha_deg": float(P_trim[k, 0]),
            "bank_deg": float(P_trim[k, 1]),
            "lat_deg": float(P_lat[k]),
            "lon_deg": float(P_lonu[k]),
            "along_track_m": float(along[k]),
            "cross_track_m": float(cross[k]),
            "peak_load_g": load,
            "limited_by": why,
        }
    return out


def _inside(destination, grid, ok, tris, plane, R) -> bool | None:
    """Is the destination in the reachable area (one landing point: that close to it)?"""
    if destination is None:
        return None
    if len(grid) == 1:
        miss = float(
            great_circle_m(
                float(grid.lat_deg[0]), float(grid.lon_deg[0]), destination[0], destination[1], R
            )
        )
        return bool(ok[0]) and miss <= POINT_INSIDE_TOL_M
    d = plane.to(destination[0], destination[1])
    return bool(len(tris) and _tri_contains(tris, d).any())


@dataclass(frozen=True, kw_only=True)
class _Points:
    """Every point of a footprint: the grid's nodes 0..n-1, then the edge points
    n..n+M-1; their trims, landings (lon also unwrapped), validity and plane
    coordinates."""

    trim: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    lonu: np.ndarray
    ok: np.ndarray
    uv: np.ndarray
    plane: MapPlane


def _points(grid, edges: _Edges, A2, ok, lon0) -> _Points:
    lat = np.concatenate([grid.lat_deg, edges.lat_deg])
    lon = np.concatenate([grid.lon_deg, edges.lon_deg])
    P_ok = np.concatenate([ok, np.ones(len(edges.mixed), bool)])
    lat_v = lat[P_ok] if P_ok.any() else lat
    plane = MapPlane(float(np.mean(lat_v)), lon0)
    return _Points(
        trim=np.vstack([A2, edges.lo_trims]) if edges.mixed else A2,
        lat=lat,
        lon=lon,
        lonu=unwrap_lon(lon, lon0),
        ok=P_ok,
        uv=plane.to(lat, lon),
        plane=plane,
    )


def _edge_trims(grid, edges: _Edges) -> list[dict]:
    return [
        {
            "alpha_deg": float(edges.lo_trims[m, 0]),
            "bank_deg": float(edges.lo_trims[m, 1]),
            "landing_lat_deg": float(edges.lat_deg[m]),
            "landing_lon_deg": float(edges.lon_deg[m]),
            "peak_load_g": float(edges.peak_load_g[m]),
            "beyond": _reasons(grid, edges.mixed[m][1]),
        }
        for m in range(len(edges.mixed))
    ]


@dataclass(frozen=True, kw_only=True)
class _Flown:
    """A grid of trims flown from a state, its edges refined, its points on the map: what
    every footprint is built from."""

    destination: tuple[float, float] | None
    current_trim: tuple[float, float]
    alphas: np.ndarray
    banks: np.ndarray
    pred: Prediction  # the grid's rows and the current trim's, last
    grid: Prediction
    current: dict
    ok: np.ndarray  # the grid's valid trims
    frame: TrackFrame
    edges: _Edges
    P: _Points
    radius_m: float
    t0: float  # perf_counter at the start of the footprint

    def footprint(
        self,
        *,
        tris,
        tri_trims,
        contours_alpha,
        contours_bank,
        boundaries,
        extremes,
        lift,
        bank_only=False,
    ) -> Footprint:
        return Footprint(
            alphas_deg=self.alphas,
            banks_deg=self.banks,
            grid=self.grid,
            current=self.current,
            current_trim=self.current_trim,
            boundary=boundaries[0] if boundaries else [],
            boundaries=boundaries,
            contours_alpha=contours_alpha,
            contours_bank=contours_bank,
            edges=extremes,
            edge_trims=_edge_trims(self.grid, self.edges),
            destination=tuple(self.destination) if self.destination else None,
            destination_inside=_inside(
                self.destination, self.grid, self.ok, tris, self.P.plane, self.radius_m
            ),
            density_factor=self.pred.density_factor,
            trajectories=len(self.pred) + self.edges.trajectories,
            compute_ms=(time.perf_counter() - self.t0) * 1e3,
            plane=self.P.plane,
            frame=self.frame,
            cells=tris,
            cell_trims=tri_trims,
            has_lift=lift,
            bank_only=bank_only,
        )


def _fly(predictor, state, destination, slew, axes, refine, skip_refine, t0) -> _Flown:
    """The grid of trims `axes(state)` → (α, σ) flown from `state` (default the scenario's
    start, trims at rest), and its valid/invalid edges refined (`_refine_edges`)."""
    state, slew, destination = _start(predictor, state, destination, slew)
    cur = current_trim(state)
    alphas, banks = axes(state, cur)
    na, nb = len(alphas), len(banks)
    pred, grid, current = _grid_prediction(predictor, state, alphas, banks, cur, slew)
    ok = grid.valid.copy()
    R = predictor.model.planet.radius_m
    frame = TrackFrame.of_state(state, R)
    lon0 = _map_lon0(grid, ok, frame, state)
    A2 = np.stack(np.meshgrid(alphas, banks, indexing="ij"), axis=-1).reshape(-1, 2)
    edges = _refine_edges(predictor, state, grid, ok, A2, na, nb, refine, slew, skip_refine)
    return _Flown(
        destination=destination,
        current_trim=cur,
        alphas=alphas,
        banks=banks,
        pred=pred,
        grid=grid,
        current=current,
        ok=ok,
        frame=frame,
        edges=edges,
        P=_points(grid, edges, A2, ok, lon0),
        radius_m=R,
        t0=t0,
    )


def _start(predictor, state, destination, slew):
    """(state, slew, destination): the scenario's start (trims at rest) when state is
    None, the scenario's destination when none is given."""
    sc = predictor.scenario
    if state is None:
        if sc is None:
            raise ValueError("footprint: no state and no scenario to start from")
        state = initial_state(sc)
        if slew is None:
            slew = False
    if destination is None and sc is not None:
        destination = sc.destination
    return state, slew, destination


def footprint(
    predictor: Predictor,
    state=None,
    n_alpha: int = 9,
    n_bank: int = 13,
    destination: tuple[float, float] | None = None,
    bank_span_deg: float | None = None,
    slew: bool | None = None,
    refine: int = 1,
    resolution: int = 400,
    skip_refine: int | None = None,
) -> Footprint:
    """The footprint of constant trims from `state` (default: the scenario's start).

    refine: bisections of every valid/invalid grid edge; skip_refine: more of those
    toward a skip-out (default SKIP_EDGE_REFINE; 0 with refine=0).

    destination: (lat, lon), default the scenario's. slew: see `Predictor`; at
    the scenario's start (state None) the trims start at rest, as
    `reentry trajectory --alpha-deg --bank-deg` does.
    """
    t0 = time.perf_counter()
    v = predictor.vehicle
    lift = has_lift(v)
    if skip_refine is None:
        skip_refine = SKIP_EDGE_REFINE if refine else 0
    f = _fly(
        predictor,
        state,
        destination,
        slew,
        lambda st, cur: grid_axes(v, n_alpha, n_bank, bank_span_deg, alpha_deg=cur[0]),
        refine,
        skip_refine,
        t0,
    )
    na, nb = len(f.alphas), len(f.banks)
    edge_of, P = f.edges.edge_of, f.P
    tris, tri_trims = _cell_triangles(f.ok, edge_of, P.uv, P.trim, na, nb)
    contours_alpha, contours_bank, segs = _contour_lines(
        f.ok, edge_of, P.lat, P.lonu, f.alphas, f.banks
    )
    return f.footprint(
        tris=tris,
        tri_trims=tri_trims,
        contours_alpha=contours_alpha,
        contours_bank=contours_bank,
        boundaries=_outline(tris, segs, P.uv, P.plane, resolution),
        extremes=_extremes(f.grid, f.edges, f.frame, P, (na, nb), lift),
        lift=lift,
    )


# --------------------------------------------------------------------------- bank only


def bank_axes(vehicle, n_bank: int) -> np.ndarray:
    """The σ of a bank-only footprint: |σ| from 0 to bank_max in n_bank steps on each
    side, σ = 0 once: from −bank_max to +bank_max."""
    bmax = vehicle.bank_max_deg
    mags = np.linspace(0.0, bmax, max(int(n_bank), 2)) if bmax > 0 else np.array([0.0])
    return np.concatenate([-mags[:0:-1], mags])


def _reach_runs(ok, edge_of, nb) -> list[list[tuple[int, int, float]]]:
    """The rungs of a bank-only reach, from σ = 0 outward, in runs of consecutive levels:
    (point on the σ < 0 side, point on the σ > 0 side, level) for every |σ| of the grid
    that lands validly on both sides, and at the end of a run the two sides' refined edge
    points when both sides turn invalid at the next level (points: grid nodes, then n + m
    for edge m, as `footprint`'s). A level that one side only can fly ends the run."""
    c = nb // 2
    runs, run = [], []
    for k in range(c + 1):
        lo, hi = c - k, c + k
        if ok[lo] and ok[hi]:
            if not run and k > 0:  # the inner end of a run: the edges toward σ = 0
                a, b = edge_of.get(frozenset((lo, lo + 1))), edge_of.get(frozenset((hi, hi - 1)))
                if a is not None and b is not None:
                    run.append((nb + a, nb + b, k - 0.5))
            run.append((lo, hi, float(k)))
            continue
        if run:
            a, b = edge_of.get(frozenset((lo, lo + 1))), edge_of.get(frozenset((hi, hi - 1)))
            if a is not None and b is not None:
                run.append((nb + a, nb + b, k - 0.5))
            runs.append(run)
            run = []
    if run:
        runs.append(run)
    return runs


def _reach_triangles(runs, P: _Points) -> tuple[np.ndarray, np.ndarray]:
    """The quads between consecutive rungs of each run, as triangles (T, 3, 2) in plane
    coordinates, and their corners' trims."""
    tris, trims = [], []
    for run in runs:
        for (a0, b0, _), (a1, b1, _) in zip(run, run[1:]):
            for t in ((a0, b0, b1), (a0, b1, a1)):
                tris.append(P.uv[list(t)])
                trims.append(P.trim[list(t)])
    return np.array(tris, float).reshape(-1, 3, 2), np.array(trims, float).reshape(-1, 3, 2)


def bank_only_footprint(
    predictor: Predictor,
    state=None,
    destination: tuple[float, float] | None = None,
    n_bank: int = 13,
    alpha_deg: float | None = None,
    slew: bool | None = None,
    refine: int = 1,
    resolution: int = 400,
) -> Footprint:
    """The footprint of a vehicle steered in bank only (the capsule): what it controls.

    It flies one α (`held_alpha`, or alpha_deg) and |σ| with the lateral logic's bank
    reversals. The trims are constant σ with each sign held, |σ| from 0 to bank_max
    (`bank_axes`): their landings are the two constant-bank lines (σ < 0 to the left
    of the track, σ > 0 to the right, meeting at lift up), the edge of each line
    refined as `footprint` refines its grid's edges. A reversal at some time lands
    anywhere between the two sides' landings (see `steering._with_reversals`), so the
    reachable area is the union of the rungs between the two sides' landings of each
    |σ| level, filled between consecutive levels: one region, with gaps only where a
    level does not land validly on both sides. `contours_alpha` holds the constant-bank
    lines (the one α's row), `contours_bank` the rungs of the grid's levels, each
    {"bank_deg": |σ|, "lines": [[σ < 0 landing, σ > 0 landing]]}. `destination_inside`
    here is the point test on that area; `reach.vehicle_footprint` replaces it with
    whether guidance's recommendation reaches the destination."""
    t0 = time.perf_counter()
    v = predictor.vehicle

    def axes(st, cur):
        a = held_alpha(predictor, st, alpha_deg)
        return np.array([min(max(a, v.alpha_min_deg), v.alpha_max_deg)]), bank_axes(v, n_bank)

    f = _fly(predictor, state, destination, slew, axes, refine, 0, t0)
    nb, ok, P, edges = len(f.banks), f.ok, f.P, f.edges
    runs = _reach_runs(ok, edges.edge_of, nb)
    tris, tri_trims = _reach_triangles(runs, P)
    contours_alpha, _, segs = _contour_lines(ok, edges.edge_of, P.lat, P.lonu, f.alphas, f.banks)
    rungs = [(lo, hi) for run in runs for lo, hi, _ in run]
    c = nb // 2
    contours_bank = [
        {
            "bank_deg": float(f.banks[c + int(k)]),
            "lines": [
                [[float(P.lat[lo]), float(P.lonu[lo])], [float(P.lat[hi]), float(P.lonu[hi])]]
            ],
        }
        for run in runs
        for lo, hi, k in run
        if k == int(k) and k > 0
    ]
    extremes = _extremes(f.grid, edges, f.frame, P, (1, nb), True)
    for e in extremes.values():  # α is not flown: the α ends of the 1-row grid bound nothing
        e["limited_by"] = [w for w in e["limited_by"] if w not in ("alpha_min", "alpha_max")]
    return f.footprint(
        tris=tris,
        tri_trims=tri_trims,
        contours_alpha=contours_alpha,
        contours_bank=contours_bank,
        boundaries=_outline(tris, segs + rungs, P.uv, P.plane, resolution),
        extremes=extremes,
        lift=True,
        bank_only=True,
    )
