"""The guidance of one session, without a network: states in, messages out.

`Guidance` is what the guidance node runs on every `sim/state` and what the
in-process closed loops (Monte Carlo, generated scenarios) run on the same
states: the predictor's density estimate fed in order, then, when asked, a
`GuidanceCommand` and a `GuidanceFootprint` for the state.

Every state it is asked about gets an answer (`command`), in every phase:

- the entry with a destination and lift to steer with: the steering
  (`steering.steer`; `reason` None when reachable, else why not);
- above the entry interface: `coast`, the trim flown held, its prediction
  from the coasting state (no air to steer with yet);
- a vehicle without lift: `no_lift`, the trim flown held;
- no destination: `no_destination`, the trim nearest to the one flown that lands
  within the limits (`landing.landing_trim`: the trim flown while it does);
- the entry over: `ended`.

A state whose step is lower than the last one's is a sim reset: every memory
(the density and L/D estimates, the steering's warm starts, lateral sign and
memo, the predictor-corrector's parameters, which steps were answered) starts
over, so a flight after a reset is the fresh flight's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from contract import messages as M
from guidance_node.footprint import TrackFrame, has_lift
from guidance_node.landing import landing_trim
from guidance_node.predictor import Predictor, current_trim
from guidance_node.reach import REACHABLE_TOL_M, vehicle_footprint
from guidance_node.results import SteeringMemory
from guidance_node.steering import auto_mode, steer
from simnode.physics.frames import great_circle_m

# --mode: the steering mode of `steer` each guidance mode uses
STEER_MODES = {"wingrove": "auto", "predictor-corrector": "predictor_corrector"}


def footprint_message(fp, step: int, t_ns: int) -> M.GuidanceFootprint:
    g = fp.grid
    flags = (
        (g.skipped_out | g.near_skip) * M.FLAG_SKIP
        + g.over_load * M.FLAG_LOAD
        + g.over_heat * M.FLAG_HEAT
        + ~(g.landed | g.skipped_out) * M.FLAG_NO_LANDING
    )
    dest = fp.destination
    return M.make(
        M.GuidanceFootprint,
        step=step,
        t_ns=t_ns,
        alphas_deg=[float(a) for a in fp.alphas_deg],
        banks_deg=[float(b) for b in fp.banks_deg],
        landing_lat_deg=g.lat_deg.tolist(),
        landing_lon_deg=g.lon_deg.tolist(),
        peak_load_g=g.peak_load_g.tolist(),
        flags=[int(f) for f in flags],
        boundary=[(float(a), float(b)) for a, b in fp.boundary],
        destination_lat_deg=dest[0] if dest else None,
        destination_lon_deg=dest[1] if dest else None,
        destination_inside=(None if fp.destination_inside is None else bool(fp.destination_inside)),
        current_lat_deg=float(fp.current["landing_lat_deg"]),
        current_lon_deg=float(fp.current["landing_lon_deg"]),
        density_factor=float(fp.density_factor),
        trajectories=int(fp.trajectories),
        compute_ms=float(fp.compute_ms),
    )


@dataclass(frozen=True, kw_only=True)
class Miss:
    """A landing against the destination: the great circle, and the landing minus the
    destination along the vehicle's ground track now (+: long) and across it (+: right).
    None throughout without a destination or a landing."""

    lat_deg: float | None = None
    lon_deg: float | None = None
    miss_m: float | None = None
    along_m: float | None = None
    cross_m: float | None = None


def miss_of(st, lat_deg, lon_deg, destination, radius_m: float) -> Miss:
    """The `Miss` of a landing at (lat, lon) seen from state `st`."""
    if lat_deg is None or not (math.isfinite(lat_deg) and math.isfinite(lon_deg)):
        return Miss()
    if destination is None:
        return Miss(lat_deg=float(lat_deg), lon_deg=float(lon_deg))
    frame = TrackFrame.of_state(st, radius_m)
    (a_land, a_dest), (c_land, c_dest) = frame.coords(
        np.array([lat_deg, destination[0]]), np.array([lon_deg, destination[1]])
    )
    return Miss(
        lat_deg=float(lat_deg),
        lon_deg=float(lon_deg),
        miss_m=float(great_circle_m(lat_deg, lon_deg, destination[0], destination[1], radius_m)),
        along_m=float(a_land - a_dest),
        cross_m=float(c_land - c_dest),
    )


def _current_fields(cur: Miss) -> dict:
    return {
        "current_lat_deg": cur.lat_deg,
        "current_lon_deg": cur.lon_deg,
        "current_miss_m": cur.miss_m,
        "current_miss_along_m": cur.along_m,
        "current_miss_cross_m": cur.cross_m,
    }


def command_message(s, step: int, t_ns: int, current: Miss) -> M.GuidanceCommand:
    """The guidance/command of a `results.Steering` answer; `current`: where the trim
    flown lands."""
    f = float
    return M.make(
        M.GuidanceCommand,
        step=step,
        t_ns=t_ns,
        alpha_deg=f(s.alpha_deg),
        bank_deg=f(s.bank_deg),
        mode=str(s.mode),
        reachable=bool(s.reachable),
        converged=bool(s.converged),
        reason=s.reason and str(s.reason),
        detail=str(s.detail),
        predicted_lat_deg=f(s.predicted_lat_deg),
        predicted_lon_deg=f(s.predicted_lon_deg),
        predicted_miss_m=f(s.predicted_miss_m),
        miss_along_m=f(s.along_track_miss_m),
        miss_cross_m=f(s.cross_track_miss_m),
        **_current_fields(current),
        peak_load_g=f(s.peak_load_g),
        peak_heat_rate_wpm2=f(s.peak_heat_rate_wpm2),
        time_to_go_s=f(s.time_to_go_s),
        density_factor=f(s.density_factor),
        iterations=int(s.iterations),
        trajectories=int(s.trajectories),
        compute_ms=f(s.compute_ms),
    )


@dataclass(frozen=True)
class Due:
    """What a lockstep guidance owes a state."""

    command: bool
    footprint: bool


class Guidance:
    """One session's guidance: `observe` every state in order, then `command` /
    `footprint` the states to answer. `mode`: a key of STEER_MODES."""

    def __init__(
        self,
        scenario,
        mode: str = "wingrove",
        every_steps: int = 20,
        footprint_every_steps: int = 200,
    ):
        if mode not in STEER_MODES:
            raise ValueError(f"guidance mode {mode!r}: one of {', '.join(STEER_MODES)}")
        self.scenario = scenario
        self.mode = mode
        self.every = max(1, int(every_steps))
        self.fp_every = max(1, int(footprint_every_steps))
        self.destination = scenario.destination
        v = scenario.model.vehicle
        self.lift = has_lift(v)
        self.flies_alpha = auto_mode(v) == "alpha_bank"
        self.steer_mode = "predictor_corrector" if mode == "predictor-corrector" else auto_mode(v)
        self.resets = 0
        self._clear()

    def _clear(self) -> None:
        # the flight starts over: a fresh predictor (its estimates) and steering memory
        self.predictor = Predictor(self.scenario)
        self.memory = SteeringMemory()
        self._warm: tuple[float, float] | None = None
        self._last_step: int | None = None
        self._cmd_step = self._fp_step = -1
        self.last: M.GuidanceCommand | None = None

    def observe(self, st) -> None:
        """Feed one state (in order) to the estimates; a step gone back is a reset."""
        if self._last_step is not None and st.step < self._last_step:
            self.resets += 1
            self._clear()
        self._last_step = st.step
        if st.phase != "ended":
            self.predictor.update(st)

    def due(self, st) -> Due:
        """Lockstep: a command for each step that is a multiple of `every` (and for the
        end), a footprint for each multiple of `fp_every`, once per step (a paused sim
        repeats its state)."""
        ended = st.phase == "ended"
        cmd = (ended or st.step % self.every == 0) and st.step > self._cmd_step
        fp = not ended and st.step % self.fp_every == 0 and st.step > self._fp_step
        return Due(command=cmd, footprint=fp)

    # -- answers -------------------------------------------------------------------
    def command(self, st, paused: bool = False) -> M.GuidanceCommand:
        """The answer to state `st` (see the module doc for each phase); `paused`
        (real time): hold the last answer and say so, without computing."""
        self._cmd_step = max(self._cmd_step, st.step)
        if st.phase == "ended":
            msg = self._ended(st)
        elif paused:
            msg = self._held(
                st,
                *self._held_trim(st),
                "paused",
                "the sim is paused: holding the last command",
                predict=False,
            )
        elif st.phase == "exo":
            msg = self._held(
                st, *current_trim(st), "coast", "above the entry interface: holding the trim flown"
            )
        elif not self.lift:
            msg = self._held(
                st,
                *current_trim(st),
                "no_lift",
                "the vehicle has no lift to steer with: holding the trim flown",
            )
        elif self.destination is None:
            flown = current_trim(st)
            t = landing_trim(self.predictor, st, *flown, self.flies_alpha)
            if t.held:
                detail = "no destination: holding the trim flown" + (
                    ", which lands within the limits" if t.valid else ": no trim lands"
                )
            else:
                detail = "no destination: the trim nearest to the one flown that lands" + (
                    " within the limits" if t.valid else " (none within the limits)"
                )
            msg = self._held(st, t.alpha_deg, t.bank_deg, "no_destination", detail, landing=t)
        else:
            s = steer(
                self.predictor,
                st,
                self.destination,
                start=self._warm,
                mode=STEER_MODES[self.mode],
                tol_m=REACHABLE_TOL_M,
                memory=self.memory,
            )
            if s.converged or s.reachable:
                self._warm = (s.alpha_deg, s.bank_deg)
            flown = None
            if s.outcome != "landed" or s.near_skip:
                s, flown = self._landing_instead(st, s)
            msg = command_message(s, st.step, st.t_ns, self._current(st, flown))
        self.last = msg
        return msg

    def footprint(self, st) -> M.GuidanceFootprint:
        self._fp_step = max(self._fp_step, st.step)
        fp = vehicle_footprint(self.predictor, st, destination=self.destination).footprint
        return footprint_message(fp, st.step, st.t_ns)

    def _landing_instead(self, st, s):
        """For a steering answer whose plan does not land (it skips out or all but skips
        out, out of reach): the trim nearest to the one flown that lands within the
        limits, with the steering's reason (a skip-out is the pilot's choice, never
        guidance's recommendation while a trim lands); the steering's answer if no trim
        lands. With the trim flown's prediction."""
        t = landing_trim(self.predictor, st, *current_trim(st), self.flies_alpha)
        row = t.prediction.row(t.row)
        if row["outcome"] != "landed" or t.prediction.near_skip[t.row]:
            return s, t.flown
        m = self._miss(st, row["landing_lat_deg"], row["landing_lon_deg"])
        return replace(
            s,
            alpha_deg=t.alpha_deg,
            bank_deg=t.bank_deg,
            predicted_lat_deg=m.lat_deg,
            predicted_lon_deg=m.lon_deg,
            predicted_miss_m=m.miss_m,
            along_track_miss_m=m.along_m,
            cross_track_miss_m=m.cross_m,
            peak_load_g=row["peak_load_g"],
            peak_heat_rate_wpm2=row["peak_heat_rate_wpm2"],
            outcome="landed",
            near_skip=False,
            time_to_go_s=row["time_to_go_s"],
            reachable=False,
            converged=False,
            reason=s.reason or ("too_long" if s.outcome == "skipped_out" else "too_short"),
            detail=f"{s.detail}; its plan does not land ({s.outcome.replace('_', ' ')}): "
            + ("the trim flown lands" if t.held else "the nearest trim that lands")
            + ("" if t.valid else " (none within the limits)"),
            trajectories=s.trajectories + t.trajectories,
        ), t.flown

    def _held_trim(self, st) -> tuple[float, float]:
        if self.last is not None:
            return self.last.alpha_deg, self.last.bank_deg
        return current_trim(st)

    def _miss(self, st, lat_deg, lon_deg) -> Miss:
        return miss_of(st, lat_deg, lon_deg, self.destination, self.predictor.model.planet.radius_m)

    def _current(self, st, p=None) -> Miss:
        """Where the trim flown lands from `st` (p: its prediction, if it was flown)."""
        if p is None:
            p = self.predictor.predict(st, [current_trim(st)])
        if not p.landed[0]:
            return Miss()
        return self._miss(st, float(p.lat_deg[0]), float(p.lon_deg[0]))

    def _held(
        self,
        st,
        alpha_deg: float,
        bank_deg: float,
        reason: str,
        detail: str,
        predict: bool = True,
        landing=None,
    ) -> M.GuidanceCommand:
        """A command holding (α, σ), with that trim's predicted landing from `st`;
        landing: the `landing.LandingTrim` that found (α, σ), whose predictions serve."""
        if landing is None and not predict and self.last is not None:
            last = self.last
            lat, lon = last.predicted_lat_deg, last.predicted_lon_deg
            load, heat, ttg = last.peak_load_g, last.peak_heat_rate_wpm2, last.time_to_go_s
            valid, n, ms = last.reachable, 0, 0.0
            cur = Miss(
                lat_deg=last.current_lat_deg,
                lon_deg=last.current_lon_deg,
                miss_m=last.current_miss_m,
                along_m=last.current_miss_along_m,
                cross_m=last.current_miss_cross_m,
            )
        else:
            if landing is not None:
                p, i, flown = landing.prediction, landing.row, landing.flown
                n, ms = landing.trajectories, landing.compute_ms
            else:
                p, i = self.predictor.predict(st, [(alpha_deg, bank_deg)]), 0
                n, ms = len(p), p.compute_ms
                flown = p if (alpha_deg, bank_deg) == current_trim(st) else None
            row = p.row(i)
            lat, lon = row["landing_lat_deg"], row["landing_lon_deg"]
            load, heat, ttg = row["peak_load_g"], row["peak_heat_rate_wpm2"], row["time_to_go_s"]
            alpha_deg, bank_deg = row["alpha_deg"], row["bank_deg"]
            valid = row["valid"]
            cur = self._current(st, flown)
        rec = self._miss(st, lat, lon)
        miss = rec.miss_m
        return M.make(
            M.GuidanceCommand,
            step=st.step,
            t_ns=st.t_ns,
            alpha_deg=float(alpha_deg),
            bank_deg=float(bank_deg),
            mode=self.steer_mode,
            reachable=bool(valid and miss is not None and miss <= REACHABLE_TOL_M),
            converged=False,
            reason=reason,
            detail=detail,
            predicted_lat_deg=_finite(lat),
            predicted_lon_deg=_finite(lon),
            predicted_miss_m=None if miss is None else _finite(miss),
            miss_along_m=rec.along_m,
            miss_cross_m=rec.cross_m,
            **_current_fields(cur),
            peak_load_g=_finite(load),
            peak_heat_rate_wpm2=_finite(heat),
            time_to_go_s=_finite(ttg),
            density_factor=float(self.predictor.density_factor),
            iterations=0,
            trajectories=int(n),
            compute_ms=float(ms),
        )

    def _ended(self, st) -> M.GuidanceCommand:
        a, b = current_trim(st)
        miss = st.range_to_go_m
        here = self._miss(st, st.lat_deg, st.lon_deg)
        return M.make(
            M.GuidanceCommand,
            step=st.step,
            t_ns=st.t_ns,
            alpha_deg=a,
            bank_deg=b,
            mode=self.steer_mode,
            reachable=bool(miss is not None and miss <= REACHABLE_TOL_M),
            converged=False,
            reason="ended",
            detail="the entry is over",
            predicted_lat_deg=st.lat_deg,
            predicted_lon_deg=st.lon_deg,
            predicted_miss_m=None if miss is None else float(miss),
            miss_along_m=here.along_m,
            miss_cross_m=here.cross_m,
            **_current_fields(here),
            peak_load_g=float(st.load_g),
            peak_heat_rate_wpm2=float(st.heat_rate_wpm2),
            time_to_go_s=0.0,
            density_factor=float(self.predictor.density_factor),
            iterations=0,
            trajectories=0,
            compute_ms=0.0,
        )


def _finite(v) -> float:
    """A prediction's figure for the wire, which refuses NaN: 0 for a row that has none."""
    v = float(v)
    return v if math.isfinite(v) else 0.0
