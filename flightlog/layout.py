"""The Rerun layout (blueprint) of a flight: which view shows which entity, where.

One layout for a live session and for a replay: `FlightViews` (flightlog/views.py)
sends it again when it learns what it depends on — the first state (the ground
track's frame, the globe's camera), the clock (`sim/status`: the loop jitter only in
real time) — and the same messages give the same layout either way.

    +------------------------------+---------------------------------+
    | Ground track (km)            | Landing and limits (text)       |
    |  track, destination,         +---------------------------------+
    |  footprint, landings         | altitude  speed       miss      |
    |                              | load      heat rate   temps     |
    +---------------+--------------+ γ         α           σ         |
    | Corridor:     | Globe        | (loop jitter: real time only)   |
    | altitude vs   | (altitude    +---------------------------------+
    | speed, limits | × 20)        | Events                          |
    +---------------+--------------+---------------------------------+

Every time series shows the whole flight (its time range and x axis are the whole
timeline); the time panel starts collapsed, following the newest data.
"""

from __future__ import annotations

from dataclasses import dataclass

import rerun.blueprint as rrb

from flightlog.charts import Bounds

ALTITUDE_EXAGGERATION = 20  # the globe's altitudes: 120 km over a 6,371 km sphere is flat
# width / height of the ground track's view in a window of about 16:10 (the view fits
# the frame it is given whatever its shape: this decides where the legend goes)
MAP_ASPECT = 1.6

MAP = "/map"
CORRIDOR = "/corridor"
WORLD = "/world"
EVENTS = "/events"
STATUS = "/status"
LOOP = "/plots/loop_ms"

MAP_NAME = "Ground track: km downrange → and left ↑ of the entry track"
CORRIDOR_NAME = "Altitude (km) against speed (km/s), with the limits"
GLOBE_NAME = f"Globe (altitude × {ALTITUDE_EXAGGERATION})"
STATUS_NAME = "Landing and limits"

# the time series, in the order of the grid (three columns)
PLOTS = {
    "/plots/altitude_km": "Altitude (km)",
    "/plots/speed_kmps": "Speed (km/s)",
    "/plots/miss_km": "Predicted miss (km)",
    "/plots/load_g": "Load factor (g)",
    "/plots/heat_rate_wpcm2": "Heat rate (W/cm²)",
    "/plots/temperature_k": "Temperatures (K)",
    "/plots/fpa_deg": "Flight path γ (deg)",
    "/plots/alpha_deg": "Attack α (deg)",
    "/plots/bank_deg": "Bank σ (deg)",
}
LOOP_NAME = "Loop jitter (ms)"

# shares of the window: the charts' column and its rows (a test finds the ground
# track by them: flightlog's browser test)
COLUMN_SHARES = (11, 9)
CHART_ROW_SHARES = (3, 2)


@dataclass(frozen=True)
class LayoutSpec:
    """What the layout depends on. realtime: the clock is real time or scaled (the
    loop jitter has a view); map_bounds / corridor_bounds: the charts' frames (None:
    Rerun fits the content); eye_position / eye_target: the globe's camera (Mm,
    planet-fixed), which then follows the vehicle."""

    realtime: bool = False
    map_bounds: Bounds | None = None
    corridor_bounds: Bounds | None = None
    eye_position: tuple[float, float, float] | None = None
    eye_target: tuple[float, float, float] | None = None


def _visual_bounds(b: Bounds | None):
    if b is None:
        return None
    return rrb.VisualBounds2D(x_range=[b.x_min, b.x_max], y_range=[b.y_min, b.y_max])


def _whole_flight() -> dict:
    """A time series' time range and x axis: the whole timeline, not a window at the
    cursor."""
    inf = rrb.TimeRangeBoundary.infinite()
    return {
        "time_ranges": [rrb.VisibleTimeRange("sim_time", start=inf, end=inf)],
        "axis_x": rrb.TimeAxis(view_range=rrb.TimeRange(start=inf, end=inf)),
    }


def blueprint(spec: LayoutSpec | None = None) -> rrb.Blueprint:
    """The layout of the sketch in the module's docstring."""
    spec = spec or LayoutSpec()
    eye = rrb.EyeControls3D(
        position=spec.eye_position,
        look_target=spec.eye_target,
        tracking_entity=f"{WORLD}/vehicle",
    )
    charts = rrb.Vertical(
        rrb.Spatial2DView(origin=MAP, name=MAP_NAME, visual_bounds=_visual_bounds(spec.map_bounds)),
        rrb.Horizontal(
            rrb.Spatial2DView(
                origin=CORRIDOR,
                name=CORRIDOR_NAME,
                visual_bounds=_visual_bounds(spec.corridor_bounds),
            ),
            rrb.Spatial3DView(origin=WORLD, name=GLOBE_NAME, eye_controls=eye),
        ),
        row_shares=list(CHART_ROW_SHARES),
    )
    plots = [rrb.TimeSeriesView(origin=p, name=t, **_whole_flight()) for p, t in PLOTS.items()]
    if spec.realtime:
        plots.append(rrb.TimeSeriesView(origin=LOOP, name=LOOP_NAME, **_whole_flight()))
    side = rrb.Vertical(
        rrb.TextDocumentView(origin=STATUS, name=STATUS_NAME),
        rrb.Grid(*plots, grid_columns=3),
        rrb.TextLogView(origin=EVENTS, name="Events"),
        row_shares=[1, 5, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(charts, side, column_shares=list(COLUMN_SHARES)),
        rrb.TimePanel(timeline="sim_time", state="collapsed", play_state="following"),
        collapse_panels=True,
    )
