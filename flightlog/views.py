"""Rerun views of a flight, fed decoded messages.

The same `FlightViews` serves the live stream (the recorder) and the replay of
an MCAP: it takes message objects of `contract.messages` and the sim time they
belong to, never zenoh samples. Time is the timeline "sim_time" (a duration,
seconds of sim time).

Entities (the 3D scene is in Mm, planet-fixed, z through the north pole):

  world/planet        sphere of the scenario's planet, with a graticule
  world/trajectory    the path so far (decimated, re-logged every `trajectory_period_s`)
  world/vehicle       the vehicle now
  world/destination   the destination, if the scenario has one
  world/footprint     the reachable area's boundary (guidance/footprint)
  plots/...           altitude, speed, flight-path angle, load factor and its limit,
                      heat rate (and its limit), temperatures, α and σ commanded vs actual,
                      loop jitter
  events              sim events and commands (TextLog)

Cost: per-state scalars and the vehicle point are buffered and sent with
`send_columns` (one call per entity per batch: ~140 µs a call against ~45 µs for
every `log` of one row), flushed when `batch_rows` rows are waiting or the oldest
is `batch_latency_s` old (wall clock), so the live view lags by at most that.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from urllib.parse import quote

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from contract import messages as m
from flightlog import WARN_EVENTS
from simnode.physics.planets import PLANETS

MM = 1e-6  # metres → Mm
EARTH_RADIUS_M = 6_371_000.0  # used only when no scenario is known

# time series: entity → (series names, colours)
SERIES = {
    "plots/altitude_km": (["altitude"], [(70, 130, 230)]),
    "plots/speed_kmps": (["speed"], [(70, 130, 230)]),
    "plots/fpa_deg": (["flight-path angle"], [(70, 130, 230)]),
    "plots/load_g": (["load factor", "limit"], [(70, 130, 230), (220, 50, 50)]),
    "plots/heat_rate_wpcm2": (["heat rate"], [(230, 120, 40)]),
    "plots/temperature_k": (
        ["radiative equilibrium", "heat sink"],
        [(230, 80, 40), (120, 80, 200)],
    ),
    "plots/alpha_deg": (["α commanded", "α"], [(150, 150, 150), (70, 130, 230)]),
    "plots/bank_deg": (["σ commanded", "σ"], [(150, 150, 150), (70, 130, 230)]),
}
TITLES = {
    "plots/altitude_km": "Altitude (km)",
    "plots/speed_kmps": "Speed (km/s)",
    "plots/fpa_deg": "Flight-path angle (deg)",
    "plots/load_g": "Load factor (g)",
    "plots/heat_rate_wpcm2": "Heat rate (W/cm²)",
    "plots/temperature_k": "Temperatures (K)",
    "plots/alpha_deg": "Angle of attack (deg)",
    "plots/bank_deg": "Bank angle (deg)",
}


def blueprint() -> rrb.Blueprint:
    """The default layout: the 3D scene and the event log left, the time series right."""
    plots = [rrb.TimeSeriesView(origin=f"/{path}", name=title) for path, title in TITLES.items()]
    plots.append(rrb.TimeSeriesView(origin="/plots/loop_ms", name="Loop jitter (ms)"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="Flight (Mm)"),
                rrb.TextLogView(origin="/events", name="Events"),
                row_shares=[3, 1],
            ),
            rrb.Grid(*plots, grid_columns=3),
            column_shares=[2, 3],
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )


def to_xyz(
    lat_deg: float, lon_deg: float, alt_m: float, radius_m: float
) -> tuple[float, float, float]:
    """Planet-fixed position in Mm (x through lat 0 lon 0, z through the north pole)."""
    r = (radius_m + alt_m) * MM
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    c = math.cos(la)
    return (r * c * math.cos(lo), r * c * math.sin(lo), r * math.sin(la))


def planet_radius_m(planet: str) -> float:
    p = PLANETS.get(planet)
    return p.radius_m if p is not None else EARTH_RADIUS_M


@dataclass
class _Batch:
    """Rows waiting for send_columns: times and, per entity, one row of values each."""

    times: list = field(default_factory=list)
    cols: dict = field(default_factory=dict)
    vehicle: list = field(default_factory=list)
    first_wall: float = 0.0


class FlightViews:
    """Turns messages into Rerun entities. Call `log(topic, msg, t_ns)` for each
    message in sim order (t_ns: the message's own, or for messages without one the
    sim time they arrived at), `flush()` now and then, `close()` at the end."""

    def __init__(
        self,
        rec: rr.RecordingStream,
        *,
        batch_rows: int = 50,
        batch_latency_s: float = 0.25,
        trajectory_period_s: float = 1.0,
        trajectory_point_s: float = 1.0,
        max_trajectory_points: int = 4000,
    ):
        self.rec = rec
        self.batch_rows = batch_rows
        self.batch_latency_s = batch_latency_s
        self.trajectory_period_ns = int(trajectory_period_s * 1e9)
        self.trajectory_point_ns = int(trajectory_point_s * 1e9)
        self.max_trajectory_points = max_trajectory_points
        self.radius_m = EARTH_RADIUS_M
        self.load_limit_g: float | None = None
        self.heat_limit_wpcm2: float | None = None
        self.scenario_info: m.ScenarioInfo | None = None
        self._b = _Batch()
        self._traj: list[tuple[float, float, float]] = []
        self._traj_t_ns = -1  # sim time of the last trajectory point
        self._traj_sent_ns = -1  # sim time the strip was last logged
        self._traj_dirty = False
        self._last_state_t_ns = 0
        self.errors = 0
        self._static()

    # -- static content ----------------------------------------------------------
    def _static(self) -> None:
        rec = self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for path, (names, colors) in SERIES.items():
            rec.log(path, rr.SeriesLines(names=names, colors=colors), static=True)
        rec.log(
            "plots/loop_ms",
            rr.SeriesLines(names=["jitter p50", "jitter p99", "jitter max"]),
            static=True,
        )
        rec.log(
            "plots/alpha_deg/guidance",
            rr.SeriesPoints(names="guidance", colors=(40, 170, 80), marker_sizes=2),
            static=True,
        )
        rec.log(
            "plots/bank_deg/guidance",
            rr.SeriesPoints(names="guidance", colors=(40, 170, 80), marker_sizes=2),
            static=True,
        )
        rec.log(
            "world/vehicle",
            rr.Points3D.from_fields(radii=0.02, colors=[(255, 80, 40)]),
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
                rr.SeriesLines(
                    names=["heat rate", "limit"], colors=[(230, 120, 40), (220, 50, 50)]
                ),
                static=True,
            )
        self._planet(self.radius_m)
        if info.destination_lat_deg is not None and info.destination_lon_deg is not None:
            p = to_xyz(info.destination_lat_deg, info.destination_lon_deg, 0.0, self.radius_m)
            self.rec.log(
                "world/destination",
                rr.Points3D(
                    [p],
                    radii=0.03,
                    colors=[(40, 200, 80)],
                    labels=["destination"],
                    show_labels=True,
                ),
                static=True,
            )
        self.rec.log(
            "events",
            rr.TextLog(
                f"scenario {info.name}: {info.vehicle} at {info.planet}, {info.rate_hz:g} Hz, "
                f"seed {info.seed}",
                level="INFO",
            ),
            static=True,
        )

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
            self._traj.clear()
            self._traj_t_ns = self._traj_sent_ns = -1
        self._last_state_t_ns = t_ns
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
        p = to_xyz(s.lat_deg, s.lon_deg, s.alt_m, self.radius_m)
        b.vehicle.append(p)
        ended = s.phase == "ended"
        if self._traj_t_ns < 0 or t_ns - self._traj_t_ns >= self.trajectory_point_ns or ended:
            self._traj.append(p)
            self._traj_t_ns = t_ns
            self._traj_dirty = True
            if len(self._traj) > self.max_trajectory_points:
                self._traj = self._traj[::2] if len(self._traj) % 2 else self._traj[::2] + [p]
        if self._traj_dirty and (
            self._traj_sent_ns < 0
            or ended
            or t_ns - self._traj_sent_ns >= self.trajectory_period_ns
        ):
            self._send_trajectory(t_ns)
        if len(b.times) >= self.batch_rows:
            self.flush()

    def _send_trajectory(self, t_ns: int) -> None:
        if len(self._traj) >= 2:
            self.rec.set_time("sim_time", duration=t_ns * 1e-9)
            self.rec.log(
                "world/trajectory",
                rr.LineStrips3D([self._traj], colors=[(255, 200, 60)], radii=0.006),
            )
        self._traj_sent_ns = t_ns
        self._traj_dirty = False

    def event(self, e: m.SimEvent) -> None:
        text = (
            f"{e.event}"
            + (f" {e.value:g}" if e.value else "")
            + (f" ({e.detail})" if e.detail else "")
        )
        self._text(e.t_ns, text, "WARN" if e.event in WARN_EVENTS else "INFO")

    def status(self, s: m.SimStatus) -> None:
        self.rec.set_time("sim_time", duration=s.t_ns * 1e-9)
        self.rec.log(
            "plots/loop_ms", rr.Scalars([s.jitter_p50_ms, s.jitter_p99_ms, s.jitter_max_ms])
        )

    def guidance(self, g: m.GuidanceCommand) -> None:
        self.rec.set_time("sim_time", duration=g.t_ns * 1e-9)
        self.rec.log("plots/alpha_deg/guidance", rr.Scalars(g.alpha_deg))
        self.rec.log("plots/bank_deg/guidance", rr.Scalars(g.bank_deg))

    def footprint(self, f: m.GuidanceFootprint) -> None:
        """The boundary as (lat_deg, lon_deg) pairs, drawn just above the surface."""
        self.rec.set_time("sim_time", duration=f.t_ns * 1e-9)
        pts = [to_xyz(lat, lon, 2_000.0, self.radius_m) for lat, lon in f.boundary]
        if len(pts) >= 2:
            pts.append(pts[0])
            color = (40, 200, 80) if f.destination_inside else (220, 120, 40)
            self.rec.log("world/footprint", rr.LineStrips3D([pts], colors=[color], radii=0.008))
        else:
            self.rec.log("world/footprint", rr.Clear(recursive=False))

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
            "world/vehicle",
            indexes=idx,
            columns=rr.Points3D.columns(positions=np.asarray(b.vehicle)),
        )
        self._b = _Batch()

    def close(self) -> None:
        self.flush()
        if self._traj_dirty:
            self._send_trajectory(self._traj_t_ns)


# ---------------------------------------------------------------------------------------
# sinks: --rrd FILE and --viewer spawn | web | URL


def _rerun_cli() -> list[str]:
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


@dataclass
class RerunOutput:
    rec: rr.RecordingStream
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
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    sinks = []
    out = RerunOutput(rec)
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
                executable_path=_rerun_cli()[0],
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
        grpc_port, web_port = _free_port(), _free_port()
        cmd = _rerun_cli() + [
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--port",
            str(grpc_port),
            "--web-viewer-port",
            str(web_port),
            "--server-memory-limit",
            memory_limit,
        ]
        out.child = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        sinks.append(rr.GrpcSink(url))
        out.address = f"http://127.0.0.1:{web_port}/?url={quote(url, safe='')}"
    elif viewer:
        if not viewer.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            raise ValueError(
                f"--viewer {viewer!r}: expected spawn, web or a rerun+http://…/proxy URL"
            )
        sinks.append(rr.GrpcSink(viewer))
        out.address = viewer
    if not sinks:  # only a viewer that failed to spawn: no Rerun at all
        return None
    rec.set_sinks(*sinks, default_blueprint=blueprint())
    try:
        rec.send_recording_name(recording_id)
    except Exception:
        pass
    if out.address:
        say(f"rerun viewer: {out.address}")
    return out
