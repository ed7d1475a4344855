"""What the browser station shows, as JSON-ready dicts built from a console link's
snapshot (no server, no browser): the same content as the terminal console's, from
the same logic (display.py: the warnings, the miss lines, the limits, the track frame).

- `TabView.frame(snap, ...)`: one frame of a tab: the instruments' numbers, the miss
  lines, the warnings, who holds control; with the footprint and the ground track when
  a footprint has come that this tab has not drawn yet.
- `footprint_view`: the footprint message in km along and across the vehicle's ground
  track (left of the track positive), the vehicle at the origin: every trim's landing,
  the lines of constant α and σ as runs of valid landings with their labels, the
  boundary, the destination, where the trim flown and the recommendation land, and the
  last few footprints' boundaries in the same frame (the history the page fades).
- `GroundTrack`: the flown path, in km from where this tab first saw the vehicle.
"""

from __future__ import annotations

import collections
import math

from contract import messages as M
from pilot_console import display as D

HISTORY = 6  # footprints kept behind the current one
TRACK_STEP_KM = 2.0  # the ground track keeps a point every this far
TRACK_MAX_POINTS = 4000


def deg_label(v: float, signed: bool = False) -> str:
    """An angle as a line's label: whole degrees unless it has a fraction worth naming."""
    txt = f"{v:+.1f}" if signed else f"{v:.1f}"
    if txt.endswith(".0"):
        txt = txt[:-2]
    if txt in ("+0", "-0"):
        txt = "0"
    return txt + "°"


def _xy(p) -> list[float] | None:
    return None if p is None else [round(p[0], 3), round(p[1], 3)]


MAX_RUNGS = 12  # a bank-only footprint's rungs drawn, at most (each labelled)
RUNG_STEPS_DEG = (5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0)


def _multiple(v: float, step: float) -> bool:
    return step == 0.0 or abs(v / step - round(v / step)) < 1e-6


def rung_step(banks_deg: list[float]) -> float:
    """The step of |σ| between the rungs drawn: the finest of RUNG_STEPS_DEG that keeps
    them to MAX_RUNGS (a capsule's footprint has one every 2.5°: 72 lines, unreadable);
    0: every rung (finer or irregular grids)."""
    if len(banks_deg) <= MAX_RUNGS:
        return 0.0
    for step in RUNG_STEPS_DEG:
        if sum(_multiple(b, step) for b in banks_deg) <= MAX_RUNGS:
            return step
    return RUNG_STEPS_DEG[-1]


def _runs(idx: list[int], pts: list) -> list[list[int]]:
    """The runs of consecutive trims (indices) whose landings are valid."""
    runs, cur = [], []
    for i in idx:
        if pts[i] is None:
            if len(cur) > 1:
                runs.append(cur)
            cur = []
        else:
            cur.append(i)
    if len(cur) > 1:
        runs.append(cur)
    return runs


def _lines(fp, pts) -> list[dict]:
    """The constant-α lines (the grid's rows), the constant-σ lines (its columns) and, for
    a bank-only footprint (one α), its rungs of constant |σ| between the two signs."""
    na, nb = len(fp.alphas_deg), len(fp.banks_deg)
    out = []
    for ia, a in enumerate(fp.alphas_deg):
        runs = _runs([ia * nb + ib for ib in range(nb)], pts)
        if runs:
            out.append(
                {"kind": "alpha", "value_deg": a, "label": "α " + deg_label(a), "runs": runs}
            )
    if na > 1:
        for ib, b in enumerate(fp.banks_deg):
            runs = _runs([ia * nb + ib for ia in range(na)], pts)
            if runs:
                out.append(
                    {
                        "kind": "bank",
                        "value_deg": b,
                        "label": "σ " + deg_label(b, signed=True),
                        "runs": runs,
                    }
                )
    else:
        mid = nb // 2
        rungs = [(mid - k, mid + k) for k in range(1, mid + 1) if mid + k < nb]
        step = rung_step([abs(fp.banks_deg[j]) for _, j in rungs])
        for i, j in rungs:
            b = abs(fp.banks_deg[j])
            if pts[i] is None or pts[j] is None or not _multiple(b, step):
                continue
            out.append(
                {
                    "kind": "bank",
                    "value_deg": b,
                    "label": "|σ| " + deg_label(b),
                    "runs": [[i, j]],
                    "label_at": "ends",
                }
            )
    return out


def frame_of(fp, state, radius_m: float):
    """The footprint's frame: along and across the ground track from `state` (SimState;
    None: from the footprint's own current landing, heading north), in km."""
    if state is not None:
        return D.track_frame(state.lat_deg, state.lon_deg, state.heading_deg, radius_m)
    return D.track_frame(fp.current_lat_deg, fp.current_lon_deg, 0.0, radius_m)


def footprint_view(fp, to, history=()) -> dict:
    """The footprint `fp` (GuidanceFootprint) in the frame `to` (`frame_of`), and the
    boundaries of `history` (earlier footprints, oldest first) in the same frame."""
    pts, over = [], []
    for i, (la, lo) in enumerate(zip(fp.landing_lat_deg, fp.landing_lon_deg)):
        flag = fp.flags[i] if i < len(fp.flags) else 0
        ok = not flag & (M.FLAG_SKIP | M.FLAG_NO_LANDING) and math.isfinite(la + lo)
        pts.append(to(la, lo) if ok else None)
        over.append(bool(flag & M.FLAG_OVER))
    dest = None
    if fp.destination_lat_deg is not None and fp.destination_lon_deg is not None:
        dest = to(fp.destination_lat_deg, fp.destination_lon_deg)
    return {
        "step": fp.step,
        "t_s": fp.t_ns * 1e-9,
        "alphas_deg": list(fp.alphas_deg),
        "banks_deg": list(fp.banks_deg),
        "bank_only": len(fp.alphas_deg) == 1,
        "points": [_xy(p) for p in pts],
        "over": over,
        "peak_load_g": [round(g, 2) for g in fp.peak_load_g],
        "lines": _lines(fp, pts),
        "boundary": [_xy(to(la, lo)) for la, lo in fp.boundary],
        "history": [[_xy(to(la, lo)) for la, lo in b] for b in history],
        "destination": _xy(dest),
        "destination_inside": fp.destination_inside,
        "current": _xy(to(fp.current_lat_deg, fp.current_lon_deg)),
        "density_factor": fp.density_factor,
        "compute_ms": fp.compute_ms,
    }


class GroundTrack:
    """The flown path in km along and across the ground track of the first state seen
    (left positive), a point every TRACK_STEP_KM; a reset (time going back) starts it
    over."""

    def __init__(self, radius_m: float):
        self.radius_m = radius_m
        self.to = None
        self.points: list[list[float]] = []
        self._t = None

    def update(self, state) -> bool:
        """Add the state's position if it moved far enough; True if the track changed."""
        if self._t is not None and state.t_ns < self._t:
            self.to, self.points = None, []
        self._t = state.t_ns
        if self.to is None:
            self.to = D.track_frame(state.lat_deg, state.lon_deg, state.heading_deg, self.radius_m)
        p = self.to(state.lat_deg, state.lon_deg)
        if self.points and math.dist(p, self.points[-1]) < TRACK_STEP_KM:
            return False
        self.points.append(_xy(p))
        if len(self.points) > TRACK_MAX_POINTS:
            self.points = self.points[::2]
        return True

    def of(self, lat: float | None, lon: float | None) -> list[float] | None:
        if self.to is None or lat is None or lon is None:
            return None
        return _xy(self.to(lat, lon))


def _state(s) -> dict | None:
    if s is None:
        return None
    return {
        "t_s": s.t_ns * 1e-9,
        "t_ns": s.t_ns,
        "step": s.step,
        "alt_m": s.alt_m,
        "speed_mps": s.speed_mps,
        "fpa_deg": s.fpa_deg,
        "heading_deg": s.heading_deg,
        "alpha_deg": s.alpha_deg,
        "bank_deg": s.bank_deg,
        "alpha_cmd_deg": s.alpha_cmd_deg,
        "bank_cmd_deg": s.bank_cmd_deg,
        "load_g": s.load_g,
        "heat_rate_wpm2": s.heat_rate_wpm2,
        "rad_eq_temp_k": s.rad_eq_temp_k,
        "heatsink_temp_k": s.heatsink_temp_k,
        "heat_load_jpm2": s.heat_load_jpm2,
        "range_m": s.range_m,
        "range_to_go_m": s.range_to_go_m,
        "phase": s.phase,
        "paused": s.paused,
        "drag_body_attached": s.drag_body_attached,
        "control_pilot_id": s.control_pilot_id,
    }


def _limits(lim: D.Limits) -> dict:
    return {
        "load_g": lim.load_g,
        "heat_wpm2": lim.heat_wpm2,
        "temp_k": lim.temp_k,
        "alpha_range_deg": list(lim.alpha_range_deg),
        "bank_max_deg": lim.bank_max_deg,
        "drag_body": lim.drag_body,
    }


def _command(c) -> dict | None:
    if c is None:
        return None
    return {
        "step": c.step,
        "alpha_deg": c.alpha_deg,
        "bank_deg": c.bank_deg,
        "mode": c.mode,
        "reachable": c.reachable,
        "reason": c.reason,
        "detail": c.detail,
        "predicted_miss_m": c.predicted_miss_m,
        "current_miss_m": c.current_miss_m,
        "time_to_go_s": c.time_to_go_s,
    }


def _status(s) -> dict | None:
    if s is None:
        return None
    return {
        "clock": s.clock,
        "rate_hz": s.rate_hz,
        "real_time_factor": s.real_time_factor,
        "overruns": s.overruns,
        "pilots": list(s.pilots),
        "pilot_silent": s.pilot_silent,
    }


class TabView:
    """One tab's frames from its link: the footprint history and the ground track it
    keeps, and which footprint it has sent (a footprint goes once, at its arrival)."""

    def __init__(self, link):
        self.link = link
        self.history: collections.deque = collections.deque(maxlen=HISTORY)
        self.track: GroundTrack | None = None
        self._fp_sent = None
        self._to = None  # the frame of the footprint last sent

    def frame(self, snap: dict) -> dict:
        link, st, lim = self.link, snap["state"], snap["limits"]
        if self.track is None or self.track.radius_m != lim.radius_m:
            self.track = GroundTrack(lim.radius_m)
        if st is not None:
            self.track.update(st)
        sit = D.Situation.of(snap, link)
        info = snap["info"]
        out = {
            "type": "frame",
            "session": link.session,
            "scenario": info.name if info is not None else None,
            "me": link.pilot_id,
            "observer": link.observer,
            "role": D.role_of(link),
            "holder": snap["holder"],
            "autopilot_id": link.autopilot_id,
            "outcome": snap["outcome"],
            "note": snap["note"],
            "state": _state(st),
            "limits": _limits(lim),
            "load_time": {"near_s": snap["load_time"].near_s, "over_s": snap["load_time"].over_s},
            "status": _status(snap["status"]),
            "command": _command(snap["command"]),
            "miss": D.miss_lines(snap["command"]),
            "warnings": D.warnings(sit, lim),
            "stray_s": snap["stray"].off_s,
        }
        fp, cmd = snap["footprint"], snap["command"]
        if fp is not None and fp is not self._fp_sent:
            if self._fp_sent is not None:
                self.history.append(self._fp_sent.boundary)
            self._fp_sent = fp
            self._to = frame_of(fp, st, lim.radius_m)
            out["footprint"] = footprint_view(fp, self._to, list(self.history))
            out["ground"] = {
                "track": self.track.points,
                "boundary": [self.track.of(la, lo) for la, lo in fp.boundary],
                "destination": self.track.of(fp.destination_lat_deg, fp.destination_lon_deg),
                "current": self.track.of(fp.current_lat_deg, fp.current_lon_deg),
            }
        if self._to is not None:
            # the markers that move between two footprints, in the last footprint's frame
            out["marks"] = {
                "vehicle": None if st is None else _xy(self._to(st.lat_deg, st.lon_deg)),
                "heading_deg": None if st is None else st.heading_deg,
                "recommended": None
                if cmd is None
                else _xy(self._to(cmd.predicted_lat_deg, cmd.predicted_lon_deg)),
                "current": None
                if cmd is None or cmd.current_lat_deg is None
                else _xy(self._to(cmd.current_lat_deg, cmd.current_lon_deg)),
                "ground_vehicle": None if st is None else self.track.of(st.lat_deg, st.lon_deg),
            }
        return out
