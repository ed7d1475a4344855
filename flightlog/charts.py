"""The two flat charts of the Rerun views, as coordinates: pure functions, no Rerun.

Rerun's 2D views draw x to the right and y *down*, with one scale for both axes and
no axes of their own, so each chart here says where things go and draws its own grid,
ticks and titles:

- the ground track: downrange and crossrange in km from a fixed origin (the first
  state, along its heading): x = along-track km (great circle), y = km right of
  that track, so that left of the track is up, as on the pilot console's map;
- the altitude–speed corridor: x = speed, y = −altitude, each scaled into a box of
  CORRIDOR_WIDTH × CORRIDOR_HEIGHT chart units (km/s against km would be 15 times
  taller than wide at one scale); its ticks are labelled in km/s and km.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simnode.physics import samebits

CORRIDOR_WIDTH = 160.0  # chart units across the speed axis
CORRIDOR_HEIGHT = 100.0  # chart units up the altitude axis


@dataclass(frozen=True)
class TrackOrigin:
    """Along-track / cross-track distances from a position and heading: along the
    great circle through it (km, + ahead) and across it (km, + right of the track)."""

    lat_deg: float
    lon_deg: float
    heading_deg: float
    radius_m: float

    def basis(self):
        """Unit vectors (planet-fixed): the origin, the track's direction there, and
        left of it."""
        la, lo, h = (math.radians(v) for v in (self.lat_deg, self.lon_deg, self.heading_deg))
        p0 = np.array([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
        east = np.array([-math.sin(lo), math.cos(lo), 0.0])
        north = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
        t0 = math.cos(h) * north + math.sin(h) * east
        return p0, t0, np.cross(p0, t0)  # the last: left of the track

    def km(self, lat_deg, lon_deg) -> np.ndarray:
        """(N, 2) of (along_km, right_km) for arrays (or scalars) of lat/lon in degrees.
        Along-track runs from −45° to 315° of arc ahead: an entry may fly more than
        halfway round the planet."""
        la = np.radians(np.atleast_1d(np.asarray(lat_deg, dtype=float)))
        lo = np.radians(np.atleast_1d(np.asarray(lon_deg, dtype=float)))
        q = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)
        p0, t0, left = self.basis()
        ang = samebits.atan2(samebits.dot(q, t0), samebits.dot(q, p0))
        r_km = self.radius_m / 1e3
        along = r_km * ((ang + 0.25 * math.pi) % (2.0 * math.pi) - 0.25 * math.pi)
        right = -r_km * samebits.asin(np.clip(samebits.dot(q, left), -1.0, 1.0))
        return np.stack([along, right], axis=-1)


@dataclass(frozen=True)
class Bounds:
    """A chart's rectangle in chart units (y down, as Rerun draws it)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float


@dataclass(frozen=True)
class Axes:
    """A chart's drawing aids: grid lines, a frame, tick labels and axis titles
    (labels are anchored at points: Rerun draws a point's label next to it)."""

    grid: list  # polylines, each (n, 2)
    frame: list  # polylines, each (n, 2)
    label_xy: np.ndarray  # (n, 2)
    labels: list[str]
    title_xy: np.ndarray  # (m, 2)
    titles: list[str]


def nice_step(span: float, target: int = 6) -> float:
    """A round step (1, 2 or 5 × 10^k) that cuts span into about `target` parts."""
    if not (span > 0 and math.isfinite(span)):
        return 1.0
    raw = span / target
    k = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if raw <= m * k:
            return m * k
    return 10.0 * k


def _ticks(lo: float, hi: float, step: float) -> np.ndarray:
    return np.arange(math.ceil(lo / step) * step, hi + 0.5 * step, step)


def _km_text(v: float) -> str:
    return f"{abs(v):,.0f} km"


def map_bounds(points_km: np.ndarray, aspect: float = 1.6, min_span_km: float = 500.0) -> Bounds:
    """The ground track's frame around points (along_km, right_km) — the origin, the
    destination, ... — with a margin (more below and left, where the ticks are), at
    least min_span_km wide, widened to width / height = aspect about its centre (the
    shape of the view, so that the frame is what shows: its corners hold the legend
    and the ticks)."""
    p = np.asarray(points_km, dtype=float).reshape(-1, 2)
    x0, x1 = float(p[:, 0].min()), float(p[:, 0].max())
    y0, y1 = float(p[:, 1].min()), float(p[:, 1].max())
    span = max(x1 - x0, y1 - y0, min_span_km)
    pad = 0.1 * span
    x0, x1, y0, y1 = x0 - 1.5 * pad, x1 + pad, y0 - pad, y1 + 1.5 * pad
    w, h = x1 - x0, y1 - y0
    if w < aspect * h:
        grow = 0.5 * (aspect * h - w)
        x0, x1 = x0 - grow, x1 + grow
    else:
        grow = 0.5 * (w / aspect - h)
        y0, y1 = y0 - grow, y1 + grow
    return Bounds(x0, x1, y0, y1)


def map_axes(b: Bounds) -> Axes:
    """A grid every round number of km over b; the downrange ticks along its bottom,
    the crossrange ticks (km left / right of the entry's track, the line y = 0) up its
    left side, and the axes' title under the downrange ticks."""
    w, h = b.x_max - b.x_min, b.y_max - b.y_min
    step = nice_step(max(w, h), 8)
    xs, ys = _ticks(b.x_min, b.x_max, step), _ticks(b.y_min, b.y_max, step)
    grid = [np.array([[x, b.y_min], [x, b.y_max]]) for x in xs]
    grid += [np.array([[b.x_min, y], [b.x_max, y]]) for y in ys]
    frame = [np.array([[b.x_min, 0.0], [b.x_max, 0.0]])]  # the entry's ground track
    row = 0.035 * max(h, 0.6 * w)  # a line of text, about
    x_left = b.x_min + 0.06 * w
    # a label hangs below its point: the bottom row of ticks and the title above the edge
    xy = [(x, b.y_max - 3.4 * row) for x in xs if x > x_left + 0.5 * step]
    text = [_km_text(x) for x, _ in xy]
    for y in ys:
        xy.append((x_left, y))
        side = "entry track" if abs(y) < 1e-9 else ("right" if y > 0 else "left")
        text.append(side if abs(y) < 1e-9 else f"{_km_text(y)} {side}")
    titles_xy = np.array([[0.5 * (b.x_min + b.x_max), b.y_max - 1.9 * row]])
    titles = ["km downrange along the entry track →  ·  crossrange: km left ↑ / right ↓"]
    return Axes(grid, frame, np.array(xy), text, titles_xy, titles)


@dataclass(frozen=True)
class CorridorChart:
    """Altitude against speed in a box: speed 0…v_max_kmps across, altitude
    0…h_max_km up (Rerun's y down: y = −height · h / h_max)."""

    v_max_kmps: float
    h_max_km: float

    @classmethod
    def for_entry(cls, speed_mps: float, alt_m: float) -> "CorridorChart":
        """A box with room above the first state: round numbers of km/s and km."""
        v = max(1.0, math.ceil(speed_mps * 1.05 / 1e3))
        h_step = nice_step(max(alt_m, 20_000.0) / 1e3, 5)
        return cls(float(v), float(math.ceil(alt_m * 1.05 / 1e3 / h_step) * h_step))

    def xy(self, speed_mps, alt_m) -> np.ndarray:
        """(N, 2) chart coordinates of speeds (m/s) and altitudes (m)."""
        v = np.atleast_1d(np.asarray(speed_mps, dtype=float)) / 1e3
        h = np.atleast_1d(np.asarray(alt_m, dtype=float)) / 1e3
        return np.stack(
            [v / self.v_max_kmps * CORRIDOR_WIDTH, -h / self.h_max_km * CORRIDOR_HEIGHT], axis=-1
        )

    def bounds(self) -> Bounds:
        return Bounds(
            -0.12 * CORRIDOR_WIDTH,
            1.04 * CORRIDOR_WIDTH,
            -1.08 * CORRIDOR_HEIGHT,
            0.14 * CORRIDOR_HEIGHT,
        )

    def axes(self) -> Axes:
        vs = _ticks(0.0, self.v_max_kmps, nice_step(self.v_max_kmps, 8))
        hs = _ticks(0.0, self.h_max_km, nice_step(self.h_max_km, 5))
        W, H = CORRIDOR_WIDTH, CORRIDOR_HEIGHT
        gx = [x / self.v_max_kmps * W for x in vs]
        gy = [-h / self.h_max_km * H for h in hs]
        grid = [np.array([[x, 0.0], [x, -H]]) for x in gx] + [
            np.array([[0.0, y], [W, y]]) for y in gy
        ]
        frame = [np.array([[0.0, -H], [0.0, 0.0], [W, 0.0]])]
        xy = [(x, 0.05 * H) for x in gx] + [(-0.06 * W, y) for y in gy]
        text = [f"{v:g}" for v in vs] + [f"{h:g}" for h in hs]
        titles_xy = np.array([[0.5 * W, 0.11 * H], [0.1 * W, -1.05 * H]])
        titles = ["speed, km/s →", "↑ altitude, km"]
        return Axes(grid, frame, np.array(xy), text, titles_xy, titles)
