"""Rerun views of a flight, fed decoded messages.

The same `FlightViews` serves the live stream (the recorder) and the replay of
an MCAP: it takes message objects of `contract.messages` and the sim time they
belong to, never zenoh samples. Time is the timeline "sim_time" (a duration,
seconds of sim time). The layout is flightlog/layout.py; the charts' coordinates
flightlog/charts.py; the words flightlog/words.py.

Entities:

  map/...         the ground track, in km from the first state along its heading
                  (charts.TrackOrigin; y down = right of that track):
                  track (the path flown), vehicle, entry, destination, footprint (the
                  reachable area's boundary, guidance/footprint), landing/now (where the
                  trim flown lands) and landing/recommended (guidance/command), grid
  corridor/...    altitude against speed (charts.CorridorChart): flown, vehicle,
                  limits/load and limits/heat (flightlog/limits.py, at the α flown),
                  peaks (peak load and heat rate so far), grid
  world/...       the globe in Mm, planet-fixed, z through the north pole, altitudes
                  × layout.ALTITUDE_EXAGGERATION: planet (with a graticule), trajectory,
                  vehicle, destination, footprint
  plots/...       altitude, speed, predicted miss (the trim flown's and the
                  recommendation's), flight-path angle, load factor and its limit, heat
                  rate (and its limit), temperatures, α and σ commanded vs actual, loop
                  jitter (real time only: a lockstep loop does not wait on a clock)
  status          TextDocument: the predicted miss in words, the load and heat margins
  events          sim events in words and units, commands (TextLog)

Paths that grow with the flight (map/track, corridor/flown, world/trajectory) get a
point every `trajectory_point_s` of sim time and are sent every
`trajectory_period_s`: the newest piece at the path itself, re-logged as it grows,
and each full piece (PIECE_POINTS points) once more at `<path>/<k>`, where it stays:
a flight of n points costs O(n) points in the recording, not O(n²).

Cost: per-state scalars and the vehicle markers are buffered and sent with
`send_columns` (one call per entity per batch: ~140 µs a call against ~45 µs for
every `log` of one row), flushed when `batch_rows` rows are waiting or the oldest
is `batch_latency_s` old (wall clock), so the live view lags by at most that.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from urllib.parse import quote

import numpy as np
import rerun as rr

from contract import messages as m
from flightlog import WARN_EVENTS, layout, words
from flightlog.charts import (
    CORRIDOR_HEIGHT,
    Axes,
    Bounds,
    CorridorChart,
    TrackOrigin,
    map_axes,
    map_bounds,
)
from flightlog.limits import LimitLine, limit_lines
from simnode.physics import samebits
from simnode.physics.planets import PLANETS
from simnode.scenario import ScenarioError, from_info

# Batches: a viewer watching live gets rows within a quarter of a second; a file only
# (--rrd) gets big chunks, which a viewer opening it loads several times faster (the
# web viewer takes minutes over the thousands of small chunks of a live-sized flight)
LIVE_BATCH_ROWS, LIVE_BATCH_LATENCY_S = 50, 0.25
FILE_BATCH_ROWS, FILE_BATCH_LATENCY_S = 4000, 2.0
FILE_BATCHER = rr.ChunkBatcherConfig(flush_tick=FILE_BATCH_LATENCY_S, flush_num_bytes=16 << 20)

MM = 1e-6  # metres → Mm
EARTH_RADIUS_M = 6_371_000.0  # used only when no scenario is known
PIECE_POINTS = 64
LIMIT_ALPHA_STEP_DEG = 1.0  # the limit lines follow the α flown by steps of this

# colours that read on the viewer's dark and light themes alike
FLOWN = (255, 170, 0)
VEHICLE = (230, 50, 50)
DESTINATION = (30, 170, 80)
REACHABLE = (100, 130, 210)
UNREACHABLE = (200, 80, 200)
RECOMMENDED = (140, 70, 220)
GRID = (140, 140, 140, 90)
AXIS = (140, 140, 140, 220)
LOAD_LIMIT = (220, 50, 50)
HEAT_LIMIT = (230, 120, 40)
LANDING_NOW = (0, 160, 170)
LEGEND = (
    (FLOWN, "flown path"),
    (VEHICLE, "vehicle"),
    (DESTINATION, "destination"),
    (LANDING_NOW, "lands: trim flown now"),
    (RECOMMENDED, "lands: guidance's recommendation"),
    (REACHABLE, "reachable area (guidance footprint)"),
)

# time series: entity → (series names, colours)
SERIES = {
    "plots/altitude_km": (["altitude"], [(70, 130, 230)]),
    "plots/speed_kmps": (["speed"], [(70, 130, 230)]),
    "plots/miss_km": (["now (trim flown)", "recommended"], [LANDING_NOW, RECOMMENDED]),
    "plots/fpa_deg": (["flight-path angle"], [(70, 130, 230)]),
    "plots/load_g": (["load factor", "limit"], [(70, 130, 230), LOAD_LIMIT]),
    "plots/heat_rate_wpcm2": (["heat rate"], [HEAT_LIMIT]),
    "plots/temperature_k": (
        ["radiative equilibrium", "heat sink"],
        [(230, 80, 40), (120, 80, 200)],
    ),
    "plots/alpha_deg": (["α commanded", "α"], [(150, 150, 150), (70, 130, 230)]),
    "plots/bank_deg": (["σ commanded", "σ"], [(150, 150, 150), (70, 130, 230)]),
}


def to_xyz(
    lat_deg: float, lon_deg: float, alt_m: float, radius_m: float
) -> tuple[float, float, float]:
    """Planet-fixed position in Mm (x through lat 0 lon 0, z through the north pole)."""
    r = (radius_m + alt_m) * MM
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    c = math.cos(la)
    return (r * c * math.cos(lo), r * c * math.sin(lo), r * math.sin(la))


def globe_xyz(lat_deg: float, lon_deg: float, alt_m: float, radius_m: float):
    """A position on the globe view: to_xyz with the altitude exaggerated."""
    return to_xyz(lat_deg, lon_deg, alt_m * layout.ALTITUDE_EXAGGERATION, radius_m)


def planet_radius_m(planet: str) -> float:
    p = PLANETS.get(planet)
    return p.radius_m if p is not None else EARTH_RADIUS_M


def _ui(points: float) -> np.ndarray:
    """A radius in UI points: the same size on screen at any zoom."""
    return rr.Radius.ui_points(points)


class _Path:
    """A polyline that grows with the flight, logged in pieces (see the module doc)."""

    def __init__(self, rec: rr.RecordingStream, path: str, make):
        self.rec, self.path, self.make = rec, path, make
        self.points: list = []  # the newest piece
        self.pieces = 0
        self.dirty = False

    def add(self, p) -> None:
        self.points.append(p)
        self.dirty = True

    def send(self) -> None:
        """Log the newest piece (at the recording's current time) if it grew."""
        if not self.dirty:
            return
        if len(self.points) >= 2:
            self.rec.log(self.path, self.make(self.points))
        if len(self.points) >= PIECE_POINTS:
            self.rec.log(f"{self.path}/{self.pieces}", self.make(self.points))
            self.pieces += 1
            self.points = self.points[-1:]  # the next piece starts where this one ends
        self.dirty = False

    def restart(self) -> None:
        """A new path (the sim was reset): the pieces logged so far stay where they are."""
        self.points = []
        self.dirty = False


@dataclass
class _Batch:
    """Rows waiting for send_columns: times and, per entity, one row of values each."""

    times: list = field(default_factory=list)
    cols: dict = field(default_factory=dict)
    globe: list = field(default_factory=list)
    first_wall: float = 0.0


@dataclass
class _Peak:
    value: float = -math.inf
    t_s: float = 0.0
    speed_mps: float = 0.0
    alt_m: float = 0.0

    def take(self, v: float, s: m.SimState) -> bool:
        if v > self.value:
            self.value, self.t_s, self.speed_mps, self.alt_m = (
                v,
                s.t_ns * 1e-9,
                s.speed_mps,
                s.alt_m,
            )
            return True
        return False


@dataclass(frozen=True)
class _Start:
    """What the first state fixes: the ground track's origin and the corridor's box."""

    origin: TrackOrigin
    chart: CorridorChart


def _runs(xy: np.ndarray) -> list[np.ndarray]:
    """The runs of finite rows of xy (n, 2) with two points or more."""
    ok = np.isfinite(xy).all(axis=1)
    out, start = [], None
    for i, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = i
        elif not good and start is not None:
            if i - start >= 2:
                out.append(xy[start:i])
            start = None
    return out


def _bold_head(line: str) -> str:
    """Markdown: the line's leading capitals (MISS, HEAT RATE) in bold."""
    return re.sub(r"^([A-Z]{2,}(?: [A-Z]{2,})*)\b", r"**\1**", line)


class FlightViews:
    """Turns messages into Rerun entities. Call `log(topic, msg, t_ns)` for each
    message in sim order (t_ns: the message's own, or for messages without one the
    sim time they arrived at), `flush()` now and then, `close()` at the end."""

    def __init__(
        self,
        rec: rr.RecordingStream,
        *,
        live: bool = True,
        batch_rows: int | None = None,
        batch_latency_s: float | None = None,
        trajectory_period_s: float = 1.0,
        trajectory_point_s: float = 1.0,
    ):
        self.rec = rec
        self.batch_rows = batch_rows or (LIVE_BATCH_ROWS if live else FILE_BATCH_ROWS)
        self.batch_latency_s = batch_latency_s or (
            LIVE_BATCH_LATENCY_S if live else FILE_BATCH_LATENCY_S
        )
        self.trajectory_period_ns = int(trajectory_period_s * 1e9)
        self.trajectory_point_ns = int(trajectory_point_s * 1e9)
        self.radius_m = EARTH_RADIUS_M
        self.load_limit_g: float | None = None
        self.heat_limit_wpcm2: float | None = None
        self.scenario_info: m.ScenarioInfo | None = None
        self.model = None  # the scenario's physics model (the limit lines); None: unknown
        self.spec = layout.LayoutSpec()
        self.start: _Start | None = None
        self._b = _Batch()
        self.globe_path = _Path(
            rec, "world/trajectory", lambda p: rr.LineStrips3D([p], colors=[FLOWN], radii=_ui(1.5))
        )
        self.map_path = _Path(rec, "map/track", self._strip2d)
        self.corridor_path = _Path(rec, "corridor/flown", self._strip2d)
        self._point_t_ns = -1  # sim time of the paths' last point
        self._sent_t_ns = -1  # sim time the paths were last sent
        self._last_state: m.SimState | None = None
        self._last_state_t_ns = 0
        self._command: m.GuidanceCommand | None = None
        self._peak_load, self._peak_heat = _Peak(), _Peak()
        self._peaks_dirty = False
        self._limit_key: tuple | None = None  # (α step, drag body) of the limit lines
        self._content: np.ndarray | None = None  # the map's content box: [[x0, y0], [x1, y1]]
        self._grid = None  # the map grid's Bounds
        self.errors = 0
        self._static()

    @staticmethod
    def _strip2d(points) -> rr.LineStrips2D:
        return rr.LineStrips2D([points], colors=[FLOWN], radii=_ui(2.5), draw_order=5.0)

    @property
    def _paths(self) -> tuple[_Path, _Path, _Path]:
        return (self.globe_path, self.map_path, self.corridor_path)

    # -- static content ----------------------------------------------------------
    def _static(self) -> None:
        rec = self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for path, (names, colors) in SERIES.items():
            rec.log(path, rr.SeriesLines(names=names, colors=colors), static=True)
        for path in ("plots/alpha_deg/guidance", "plots/bank_deg/guidance"):
            rec.log(
                path,
                rr.SeriesPoints(names="guidance", colors=(40, 170, 80), marker_sizes=2),
                static=True,
            )
        rec.log(
            "world/vehicle",
            rr.Points3D.from_fields(radii=_ui(5.0), colors=[VEHICLE]),
            static=True,
        )
        for path in ("map/vehicle", "corridor/vehicle"):
            rec.log(
                path,
                rr.Points2D.from_fields(radii=_ui(5.0), colors=[VEHICLE], draw_order=10.0),
                static=True,
            )
        self._planet(EARTH_RADIUS_M)

    def _planet(self, radius_m: float) -> None:
        R = radius_m * MM
        self.rec.log(
            "world/planet",
            rr.Ellipsoids3D(half_sizes=[[R, R, R]], colors=[(60, 90, 140)], fill_mode="solid"),
            static=True,
        )
        strips = []
        ang = np.radians(np.linspace(0.0, 360.0, 145))
        k = 1.002 * R
        for lat in range(-60, 61, 30):  # parallels
            la = math.radians(lat)
            strips.append(
                np.c_[
                    k * math.cos(la) * np.cos(ang),
                    k * math.cos(la) * np.sin(ang),
                    np.full_like(ang, k * math.sin(la)),
                ]
            )
        half = np.radians(np.linspace(-90.0, 90.0, 73))
        for lon in range(0, 360, 30):  # meridians
            lo = math.radians(lon)
            strips.append(
                np.c_[
                    k * np.cos(half) * math.cos(lo),
                    k * np.cos(half) * math.sin(lo),
                    k * np.sin(half),
                ]
            )
        self.rec.log(
            "world/planet/graticule",
            rr.LineStrips3D(strips, colors=[(150, 170, 200)], radii=0.004),
            static=True,
        )

    def _axes(self, path: str, axes: Axes, static: bool) -> None:
        """A chart's grid, frame, tick labels and titles under `path`."""
        rec = self.rec
        rec.log(
            f"{path}/lines",
            rr.LineStrips2D(axes.grid, colors=[GRID], radii=_ui(0.75), draw_order=-20.0),
            static=static,
        )
        rec.log(
            f"{path}/frame",
            rr.LineStrips2D(axes.frame, colors=[AXIS], radii=_ui(1.0), draw_order=-15.0),
            static=static,
        )
        for sub, xy, text in (
            ("ticks", axes.label_xy, axes.labels),
            ("titles", axes.title_xy, axes.titles),
        ):
            rec.log(
                f"{path}/{sub}",
                rr.Points2D(
                    xy,
                    labels=text,
                    show_labels=True,
                    radii=_ui(0.5),
                    colors=[AXIS],
                    draw_order=-10.0,
                ),
                static=static,
            )

    def scenario(self, info: m.ScenarioInfo) -> None:
        """Planet, destination and limit lines of the scenario (static)."""
        self.scenario_info = info
        self.radius_m = planet_radius_m(info.planet)
        self.load_limit_g = info.load_limit_g
        hl = info.heat_limit_wpm2
        heat_limit = hl / 1e4 if hl is not None and hl > 0 else None
        if heat_limit != self.heat_limit_wpcm2:
            self.flush()  # the heat series' width changes
            self.heat_limit_wpcm2 = heat_limit
        if heat_limit is not None:
            self.rec.log(
                "plots/heat_rate_wpcm2",
                rr.SeriesLines(names=["heat rate", "limit"], colors=[HEAT_LIMIT, LOAD_LIMIT]),
                static=True,
            )
        self._planet(self.radius_m)
        if info.destination_lat_deg is not None and info.destination_lon_deg is not None:
            p = to_xyz(info.destination_lat_deg, info.destination_lon_deg, 0.0, self.radius_m)
            self.rec.log(
                "world/destination",
                rr.Points3D(
                    [p],
                    radii=_ui(6.0),
                    colors=[DESTINATION],
                    labels=["destination"],
                    show_labels=True,
                ),
                static=True,
            )
            self._map_destination()
        # at sim time 0, not static: static rows of an entity hide its timed ones (every
        # event would vanish under this line)
        self.rec.set_time("sim_time", duration=0.0)
        self.rec.log(
            "events/scenario",
            rr.TextLog(
                f"scenario {info.name}: {info.vehicle} at {info.planet}, {info.rate_hz:g} Hz, "
                f"seed {info.seed}",
                level="INFO",
            ),
        )
        try:
            self.model = from_info(info).model
        except ScenarioError:
            self.model = None  # no limit lines: the corridor marks the peaks only

    def _destination_km(self) -> np.ndarray | None:
        info = self.scenario_info
        if self.start is None or info is None or info.destination_lat_deg is None:
            return None
        return self.start.origin.km(info.destination_lat_deg, info.destination_lon_deg)

    def _map_destination(self) -> None:
        d = self._destination_km()
        if d is not None:
            self.rec.log(
                "map/destination",
                rr.Points2D(
                    d,
                    radii=_ui(6.0),
                    colors=[DESTINATION],
                    labels=["destination"],
                    show_labels=True,
                    draw_order=9.0,
                ),
                static=True,
            )
            self._include(d)

    # -- the first state fixes the charts --------------------------------------------
    def _begin(self, s: m.SimState) -> None:
        origin = TrackOrigin(s.lat_deg, s.lon_deg, s.heading_deg, self.radius_m)
        chart = CorridorChart.for_entry(s.speed_mps, s.alt_m)
        self.start = _Start(origin, chart)
        self.rec.set_time("sim_time", duration=s.t_ns * 1e-9)
        self.rec.log(
            "map/entry",
            rr.Points2D([(0.0, 0.0)], radii=_ui(4.0), colors=[AXIS]),
            static=True,
        )
        self._axes("corridor/grid", chart.axes(), static=True)
        self._include(np.zeros((1, 2)))
        self._map_destination()
        self._send_grid()
        d = self._destination_km()
        # the globe's camera: to the right of the track, above it and a little ahead,
        # where the path's rise and fall shows against the planet's limb
        p = np.array(globe_xyz(s.lat_deg, s.lon_deg, s.alt_m, self.radius_m))
        up = p / samebits.norm3(p)
        _, ahead, left = origin.basis()
        eye = p + 0.7 * self.radius_m * MM * (0.4 * ahead + 0.6 * up - 1.0 * left)
        self._relayout(
            map_bounds=self._frame_map(d) if d is not None else None,
            corridor_bounds=chart.bounds(),
            eye_position=tuple(float(v) for v in eye),
            eye_target=tuple(float(v) for v in p),
        )

    def _frame_map(self, far_km: np.ndarray) -> Bounds:
        """The ground track's frame: the entry and `far_km` (the destination, or without
        one the first predicted landing), with a legend in its top right corner. The
        footprint is left out: the first ones reach much farther than the flight."""
        b = map_bounds(np.vstack([np.zeros((1, 2)), far_km]), layout.MAP_ASPECT)
        w, h = b.x_max - b.x_min, b.y_max - b.y_min
        row = 0.05 * h  # a line of text, about
        # top right, clear of the crossrange ticks on the left; a label is centred on
        # its point: the points about half a label's width in
        items = [it for it in LEGEND if it[0] != DESTINATION or self._destination_km() is not None]
        xy = [(b.x_max - 0.15 * w, b.y_min + row * (i + 0.8)) for i in range(len(items))]
        self.rec.log(
            "map/legend",
            rr.Points2D(
                xy,
                colors=[c for c, _ in items],
                labels=[t for _, t in items],
                show_labels=True,
                radii=_ui(4.0),
                draw_order=12.0,
            ),
            static=True,
        )
        return b

    def _relayout(self, **changes) -> None:
        """Send the layout again if what it depends on changed."""
        spec = replace(self.spec, **changes)
        if spec != self.spec:
            self.spec = spec
            self.rec.send_blueprint(layout.blueprint(spec), make_active=True, make_default=True)

    def _include(self, xy_km: np.ndarray) -> None:
        """Grow the map's content box to hold these points (the grid follows it)."""
        xy = np.asarray(xy_km, dtype=float).reshape(-1, 2)
        xy = xy[np.isfinite(xy).all(axis=1)]
        if not len(xy):
            return
        box = np.array([xy.min(axis=0), xy.max(axis=0)])
        if self._content is None:
            self._content = box
        else:
            self._content = np.array(
                [np.minimum(self._content[0], box[0]), np.maximum(self._content[1], box[1])]
            )

    def _send_grid(self) -> None:
        """The map grid, logged again when the content has grown out of it."""
        c = self._content
        g = self._grid
        if c is None or (
            g is not None
            and g.x_min <= c[0, 0]
            and c[1, 0] <= g.x_max
            and g.y_min <= c[0, 1]
            and c[1, 1] <= g.y_max
        ):
            return
        self._grid = map_bounds(c, layout.MAP_ASPECT)
        self._axes("map/grid", map_axes(self._grid), static=False)

    # -- messages ------------------------------------------------------------------
    def log(self, topic: str, msg, t_ns: int | None = None) -> None:
        """One decoded message of `topic`; t_ns defaults to the message's own."""
        if t_ns is None:
            t_ns = getattr(msg, "t_ns", self._last_state_t_ns)
        if topic == "sim/state":
            self.state(msg)
        elif topic == "sim/event":
            self.event(msg)
        elif topic == "sim/scenario":
            self.scenario(msg)
        elif topic == "sim/status":
            self.status(msg)
        elif topic == "sim/command":
            self._text(
                t_ns,
                f"command {msg.action} by {msg.pilot_id}"
                + (f" → {msg.target}" if msg.target else ""),
                "INFO",
            )
        elif topic == "guidance/command":
            self.guidance(msg)
        elif topic == "guidance/footprint":
            self.footprint(msg)
        # pilot/control: the accepted command is in sim/state (α, σ commanded)

    def state(self, s: m.SimState) -> None:
        t_ns = s.t_ns
        if t_ns < self._last_state_t_ns:  # the sim was reset: a new path
            self.flush()
            for p in self._paths:
                p.restart()
            self._point_t_ns = self._sent_t_ns = -1
            self._peak_load, self._peak_heat = _Peak(), _Peak()
        self._last_state_t_ns = t_ns
        self._last_state = s
        if self.start is None:
            self._begin(s)
        b = self._b
        if not b.times:
            b.first_wall = time.monotonic()
        b.times.append(t_ns * 1e-9)
        c = b.cols
        load = [s.load_g, self.load_limit_g if self.load_limit_g is not None else math.nan]
        heat = (
            [s.heat_rate_wpm2 / 1e4, self.heat_limit_wpcm2]
            if self.heat_limit_wpcm2 is not None
            else [s.heat_rate_wpm2 / 1e4]
        )
        for path, row in (
            ("plots/altitude_km", [s.alt_m / 1e3]),
            ("plots/speed_kmps", [s.speed_mps / 1e3]),
            ("plots/fpa_deg", [s.fpa_deg]),
            ("plots/load_g", load),
            ("plots/heat_rate_wpcm2", heat),
            ("plots/temperature_k", [s.rad_eq_temp_k, s.heatsink_temp_k]),
            ("plots/alpha_deg", [s.alpha_cmd_deg, s.alpha_deg]),
            ("plots/bank_deg", [s.bank_cmd_deg, s.bank_deg]),
        ):
            c.setdefault(path, []).append(row)
        b.globe.append(globe_xyz(s.lat_deg, s.lon_deg, s.alt_m, self.radius_m))
        self._peaks_dirty |= self._peak_load.take(s.load_g, s)
        self._peaks_dirty |= self._peak_heat.take(s.heat_rate_wpm2, s)
        ended = s.phase == "ended"
        if self._point_t_ns < 0 or t_ns - self._point_t_ns >= self.trajectory_point_ns or ended:
            self._add_point(s)
        if self._sent_t_ns < 0 or ended or t_ns - self._sent_t_ns >= self.trajectory_period_ns:
            self._send_paths(t_ns)
        if len(b.times) >= self.batch_rows:
            self.flush()

    def _add_point(self, s: m.SimState) -> None:
        """A point of the paths, and the charts' vehicle markers there (the globe's
        marker moves with every state)."""
        self._point_t_ns = s.t_ns
        self.rec.set_time("sim_time", duration=s.t_ns * 1e-9)
        self.globe_path.add(globe_xyz(s.lat_deg, s.lon_deg, s.alt_m, self.radius_m))
        xy = self.start.origin.km(s.lat_deg, s.lon_deg)
        self.map_path.add(xy[0])
        self._include(xy)
        vc = self.start.chart.xy(s.speed_mps, s.alt_m)
        self.corridor_path.add(vc[0])
        self.rec.log("map/vehicle", rr.Points2D(xy))
        self.rec.log("corridor/vehicle", rr.Points2D(vc))

    def _send_paths(self, t_ns: int) -> None:
        """The paths, the peaks, the limit lines, the map grid and the status text, at
        t_ns: what changes with the flight at the paths' period."""
        self.rec.set_time("sim_time", duration=t_ns * 1e-9)
        for p in self._paths:
            p.send()
        if self._peaks_dirty:
            self._send_peaks()
        if self._last_state is not None:
            self._limit_lines(self._last_state)
        self._send_grid()
        self._send_status()
        self._sent_t_ns = t_ns

    def _send_peaks(self) -> None:
        """The peak load and heat rate so far on the corridor, their labels set off
        above and below the points (they are often close together)."""
        chart = self.start.chart
        pts, labels, at, colors = [], [], [], []
        for peak, text, color, dy in (
            (self._peak_load, f"peak {self._peak_load.value:.2f} g", LOAD_LIMIT, 1.0),
            (self._peak_heat, f"peak {self._peak_heat.value / 1e4:.0f} W/cm²", HEAT_LIMIT, -1.0),
        ):
            if peak.value > 0:
                xy = chart.xy(peak.speed_mps, peak.alt_m)[0]
                pts.append(xy)
                at.append(xy + (0.0, dy * 0.07 * CORRIDOR_HEIGHT))
                labels.append(f"{text} at {peak.t_s:.0f} s")
                colors.append(color)
        if pts:
            self.rec.log(
                "corridor/peaks",
                rr.Points2D(pts, colors=colors, radii=_ui(5.0), draw_order=8.0),
            )
            self.rec.log(
                "corridor/peaks/labels",
                rr.Points2D(
                    at,
                    labels=labels,
                    show_labels=True,
                    colors=colors,
                    radii=_ui(0.5),
                    draw_order=8.0,
                ),
            )
        self._peaks_dirty = False

    def _limit_lines(self, s: m.SimState) -> None:
        """The limit lines at the α flown, again when it has moved a step."""
        if self.model is None or self.start is None:
            return
        key = (round(s.alpha_deg / LIMIT_ALPHA_STEP_DEG), s.drag_body_attached)
        if key == self._limit_key:
            return
        self._limit_key = key
        chart = self.start.chart
        lines = limit_lines(self.model, s.alpha_deg, s.drag_body_attached, chart.v_max_kmps * 1e3)
        for line in lines:
            self._log_limit(line, chart)

    def _log_limit(self, line: LimitLine, chart: CorridorChart) -> None:
        """A limit line, and its label just under it (on the side that is over the
        limit)."""
        heat = line.what == "heat rate"
        name = "heat" if heat else "load"
        limit = f"{line.limit / 1e4:g} W/cm²" if heat else f"{line.limit:g} g"
        xy = chart.xy(line.speed_mps, line.alt_m)
        color = HEAT_LIMIT if heat else LOAD_LIMIT
        trim = "" if heat else f" (α {line.alpha_deg:.1f}°)"  # the heat rate is any α's
        self.rec.log(
            f"corridor/limits/{name}",
            rr.LineStrips2D(_runs(xy), colors=[color], radii=_ui(1.5), draw_order=-5.0),
        )
        ok = np.flatnonzero(np.isfinite(xy).all(axis=1))
        if not len(ok):
            return
        # where the line is high enough for the label to stay above the speed axis, the
        # load's left of the middle and the heat rate's right of it (apart if both)
        high = ok[line.alt_m[ok] >= 0.15 * chart.h_max_km * 1e3]
        ok = high if len(high) else ok
        v_at = (0.6 if heat else 0.35) * chart.v_max_kmps * 1e3
        at = xy[ok[np.argmin(np.abs(line.speed_mps[ok] - v_at))]] + (0.0, 0.07 * CORRIDOR_HEIGHT)
        self.rec.log(
            f"corridor/limits/{name}_label",
            rr.Points2D(
                [at],
                labels=[f"{line.what} > {limit} below this line{trim}"],
                show_labels=True,
                colors=[color],
                radii=_ui(0.5),
                draw_order=-5.0,
            ),
        )

    def _send_status(self) -> None:
        """The miss and the margins to the limits, in words (TextDocument)."""
        s = self._last_state
        if s is None:
            return
        lines = [words.landing_words(self._command)] if self._command is not None else []
        lines.append(
            words.limit_words(
                "LOAD",
                s.load_g,
                self._peak_load.value,
                self._peak_load.t_s,
                self.load_limit_g,
                "g",
            )
        )
        hl = self.heat_limit_wpcm2
        lines.append(
            words.limit_words(
                "HEAT RATE",
                s.heat_rate_wpm2 / 1e4,
                self._peak_heat.value / 1e4,
                self._peak_heat.t_s,
                hl,
                "W/cm²",
            )
        )
        text = "  \n".join(_bold_head(line) for line in lines)
        self.rec.log("status", rr.TextDocument(text, media_type="text/markdown"))

    def event(self, e: m.SimEvent) -> None:
        level = "WARN" if e.event in WARN_EVENTS else "INFO"
        self._text(e.t_ns, words.event_words(e), level)

    def status(self, s: m.SimStatus) -> None:
        """The loop jitter, in real time only: a lockstep loop does not keep a clock."""
        if s.clock == "lockstep":
            return
        if not self.spec.realtime:
            self.rec.log(
                "plots/loop_ms",
                rr.SeriesLines(names=["jitter p50", "jitter p99", "jitter max"]),
                static=True,
            )
            self._relayout(realtime=True)
        self.rec.set_time("sim_time", duration=s.t_ns * 1e-9)
        self.rec.log(
            "plots/loop_ms", rr.Scalars([s.jitter_p50_ms, s.jitter_p99_ms, s.jitter_max_ms])
        )

    def guidance(self, g: m.GuidanceCommand) -> None:
        """The commanded trim, the predicted miss, where the trims land on the map."""
        self._command = g
        self.rec.set_time("sim_time", duration=g.t_ns * 1e-9)
        self.rec.log("plots/alpha_deg/guidance", rr.Scalars(g.alpha_deg))
        self.rec.log("plots/bank_deg/guidance", rr.Scalars(g.bank_deg))
        if g.predicted_miss_m is not None:
            now = g.current_miss_m / 1e3 if g.current_miss_m is not None else math.nan
            self.rec.log("plots/miss_km", rr.Scalars([now, g.predicted_miss_m / 1e3]))
        if self.start is None:
            return
        origin = self.start.origin
        rec_km = origin.km(g.predicted_lat_deg, g.predicted_lon_deg)
        self.rec.log(
            "map/landing/recommended",
            rr.Points2D(rec_km, colors=[RECOMMENDED], radii=_ui(4.5), draw_order=8.0),
        )
        self._include(rec_km)
        if self.spec.map_bounds is None and self._destination_km() is None:
            self._relayout(map_bounds=self._frame_map(rec_km))
        if g.current_lat_deg is not None and g.current_lon_deg is not None:
            now_km = origin.km(g.current_lat_deg, g.current_lon_deg)
            self.rec.log(
                "map/landing/now",
                rr.Points2D(now_km, colors=[LANDING_NOW], radii=_ui(4.5), draw_order=8.0),
            )
            self._include(now_km)
        else:
            self.rec.log("map/landing/now", rr.Clear(recursive=False))

    def footprint(self, f: m.GuidanceFootprint) -> None:
        """The boundary as (lat_deg, lon_deg) pairs: on the map, and on the globe just
        above the surface."""
        self.rec.set_time("sim_time", duration=f.t_ns * 1e-9)
        inside = f.destination_inside
        color = REACHABLE if inside or inside is None else UNREACHABLE
        if len(f.boundary) < 2:
            self.rec.log("world/footprint", rr.Clear(recursive=False))
            self.rec.log("map/footprint", rr.Clear(recursive=False))
            return
        pts = [to_xyz(lat, lon, 2_000.0, self.radius_m) for lat, lon in f.boundary]
        pts.append(pts[0])
        self.rec.log("world/footprint", rr.LineStrips3D([pts], colors=[color], radii=_ui(1.5)))
        if self.start is None:
            return
        lat, lon = np.asarray(f.boundary, dtype=float).T
        km = self.start.origin.km(lat, lon)
        label = "reachable area" + (
            ""
            if inside is None
            else ": destination inside"
            if inside
            else ": destination out of reach"
        )
        self.rec.log(
            "map/footprint",
            rr.LineStrips2D(
                [np.vstack([km, km[:1]])],
                colors=[color],
                radii=_ui(1.5),
                labels=[label],
                show_labels=True,
                draw_order=-5.0,
            ),
        )

    def _text(self, t_ns: int, text: str, level: str) -> None:
        self.rec.set_time("sim_time", duration=t_ns * 1e-9)
        self.rec.log("events", rr.TextLog(text, level=level))

    # -- batching --------------------------------------------------------------------
    def due(self) -> bool:
        """Rows have waited longer than batch_latency_s (wall clock)."""
        return bool(self._b.times) and time.monotonic() - self._b.first_wall >= self.batch_latency_s

    def flush(self) -> None:
        b = self._b
        if not b.times:
            return
        idx = [rr.TimeColumn("sim_time", duration=np.asarray(b.times))]
        n = len(b.times)
        for path, rows in b.cols.items():
            arr = np.asarray(rows, dtype=np.float64)
            k = arr.shape[1]
            cols = rr.Scalars.columns(scalars=arr.ravel())
            if k > 1:
                cols = cols.partition(np.full(n, k))
            self.rec.send_columns(path, indexes=idx, columns=cols)
        self.rec.send_columns(
            "world/vehicle", indexes=idx, columns=rr.Points3D.columns(positions=np.asarray(b.globe))
        )
        self._b = _Batch()

    def close(self) -> None:
        self.flush()
        if any(p.dirty for p in self._paths) or self._peaks_dirty:
            self._send_paths(self._last_state_t_ns)


# ---------------------------------------------------------------------------------------
# sinks: --rrd FILE and --viewer spawn | web | URL


def viewer_command() -> list[str]:
    """The real viewer binary (the venv's `rerun` is a shim that starts it as a child)."""
    try:
        import rerun_cli

        exe = os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")
        if os.access(exe, os.X_OK):
            return [exe]
    except ImportError:
        pass
    shim = os.path.join(os.path.dirname(sys.executable), "rerun")
    return [shim if os.access(shim, os.X_OK) else (shutil.which("rerun") or "rerun")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass(frozen=True, kw_only=True)
class WebViewer:
    """The viewer binary serving the web viewer on 127.0.0.1 (`rerun --serve-web`)."""

    command: list[str]
    web_port: int  # the page
    grpc_url: str  # the recordings it serves
    page_url: str  # the page, opened on grpc_url


def web_viewer(*more: str) -> WebViewer:
    """The command that serves the web viewer on two free loopback ports; `more`: its
    further arguments (a memory limit, a recording file to serve)."""
    grpc_port, web_port = _free_port(), _free_port()
    grpc_url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    command = viewer_command() + [
        "--serve-web",
        "--bind",
        "127.0.0.1",
        "--port",
        str(grpc_port),
        "--web-viewer-port",
        str(web_port),
        *more,
    ]
    return WebViewer(
        command=command,
        web_port=web_port,
        grpc_url=grpc_url,
        page_url=f"http://127.0.0.1:{web_port}/?url={quote(grpc_url, safe='')}",
    )


@dataclass
class RerunOutput:
    rec: rr.RecordingStream
    live: bool  # a viewer watches: send small batches often; else big ones (a file)
    address: str | None = None  # what to print: the web viewer's URL, the gRPC URL
    child: subprocess.Popen | None = None

    def close(self, timeout_s: float = 5.0) -> None:
        try:
            self.rec.flush(timeout_sec=timeout_s)
        except Exception:
            pass
        try:
            self.rec.disconnect()
        except Exception:
            pass
        if self.child is not None and self.child.poll() is None:
            # the recorder is done: the viewer goes with it (the .rrd is the durable copy)
            try:
                os.killpg(self.child.pid, signal.SIGTERM)
                self.child.wait(timeout=3)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.child.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.child.wait(timeout=3)


def open_output(
    recording_id: str,
    rrd: str | None = None,
    viewer: str | None = None,
    application_id: str = "reentry",
    memory_limit: str = "512MiB",
    say=print,
) -> RerunOutput | None:
    """A recording stream sending to a file and/or a viewer, with the default blueprint.

    viewer: "spawn" (native viewer, needs a display), "web" (a web viewer and its gRPC
    proxy on 127.0.0.1, started as a child `rerun --serve-web --bind 127.0.0.1`; the
    SDK's own serve_web_viewer binds 0.0.0.0), or a gRPC URL
    (rerun+http://host:port/proxy) of a running viewer/server. None if the only sink
    asked for was a native viewer that could not be spawned (a stream without sinks
    would buffer everything in memory)."""
    live = viewer is not None
    rec = rr.RecordingStream(
        application_id, recording_id=recording_id, batcher_config=None if live else FILE_BATCHER
    )
    sinks = []
    out = RerunOutput(rec, live)
    if rrd:
        sinks.append(rr.FileSink(rrd))
    if viewer == "spawn":
        # the native viewer, detached (it outlives the recorder); it needs a display
        port = _free_port()
        try:
            rr.spawn(
                port=port,
                connect=False,
                memory_limit="25%",
                recording=rec,
                executable_path=viewer_command()[0],
            )
        except Exception as e:  # noqa: BLE001 - record anyway
            say(
                f"rerun viewer: cannot spawn the native viewer ({str(e).splitlines()[0]}); "
                "recording without it"
            )
        else:
            url = f"rerun+http://127.0.0.1:{port}/proxy"
            sinks.append(rr.GrpcSink(url))
            out.address = url
    elif viewer == "web":
        web = web_viewer("--server-memory-limit", memory_limit)
        out.child = subprocess.Popen(
            web.command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        sinks.append(rr.GrpcSink(web.grpc_url))
        out.address = web.page_url
    elif viewer:
        if not viewer.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            raise ValueError(
                f"--viewer {viewer!r}: expected spawn, web or a rerun+http://…/proxy URL"
            )
        sinks.append(rr.GrpcSink(viewer))
        out.address = viewer
    if not sinks:  # only a viewer that failed to spawn: no Rerun at all
        return None
    rec.set_sinks(*sinks, default_blueprint=layout.blueprint())
    try:
        rec.send_recording_name(recording_id)
    except Exception:
        pass
    if out.address:
        say(f"rerun viewer: {out.address}")
    return out
