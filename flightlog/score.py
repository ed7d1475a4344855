"""A flight log scored: one `SegmentScore` per flight between resets, from the log's
sim/state and sim/event messages alone.

    flights = segments(load("f.mcap"))            # the states and events of each flight
    scores = [score(s, Limits.of(recorded_scenario(fl)), destination) for s in flights]

A segment starts at the log's first state and again where the step goes back, or at a
`reset` sim/event (a reset whose fresh first state was lost), as `reentry resim` splits
them. Times near and over a limit are sim time: the interval from one state to the
next counts when the value at the next is at or above 90 % of the limit (near) or
above it (over), the pilot console's rule (pilot_console.display.NearLimit), so the
report and the console say the same. The heat-rate limit is the scenario's, when it
has one; the temperature's is the radiation-equilibrium temperature at that heat rate
(pilot_console.display.Limits, as the console shows it). The miss's parts are along
the ground track at the end and across it, the console's long / short, left / right.

A bank reversal is a change of the flown σ's sign; σ within REVERSAL_DEADBAND_DEG of
zero (lift up, or rolling through it) has no sign, so a roll through zero counts once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contract import messages as m
from flightlog.charts import TrackOrigin
from flightlog.logtool import Flight
from pilot_console.display import Limits, NearLimit

NEAR_FRACTION = 0.9
REVERSAL_DEADBAND_DEG = 5.0


@dataclass(frozen=True)
class Segment:
    """One flight of a log, from its start or a reset to the next reset or the end."""

    index: int  # 1, 2, ... in the log
    states: tuple  # m.SimState, in file order
    events: tuple  # m.SimEvent of this flight, in file order
    guidance: tuple  # m.GuidanceCommand
    footprints: tuple  # m.GuidanceFootprint
    ended_by_reset: bool


@dataclass(frozen=True)
class LimitScore:
    """One quantity against its limit over a flight."""

    name: str  # "load", "heat rate", "temperature"
    unit: str  # "g", "W/m²", "K"
    limit: float | None  # None: the scenario sets none
    peak: float
    t_peak_s: float
    near_s: float  # sim time at or above NEAR_FRACTION of the limit (over included)
    over_s: float  # sim time above the limit

    @property
    def peak_share(self) -> float | None:
        """The peak as a fraction of the limit."""
        return self.peak / self.limit if self.limit else None


@dataclass(frozen=True)
class SegmentScore:
    """The debrief's figures of one flight."""

    index: int
    outcome: str  # landed, skipped_out, ground_impact, timeout, reset, flying, aborted
    t_start_s: float
    t_end_s: float
    steps: int  # states in the flight
    paused_states: int
    miss_m: float | None  # last state's range to go to the destination; None without one
    # that miss along the vehicle's ground track at the end (+: beyond the destination,
    # long) and across it (+: right of it), as the console says it; None without one
    miss_along_m: float | None
    miss_cross_m: float | None
    final_alt_m: float
    final_speed_mps: float
    range_m: float
    load: LimitScore
    heat_rate: LimitScore
    temperature: LimitScore  # radiation-equilibrium temperature
    peak_heatsink_temp_k: float
    heat_load_jpm2: float
    bank_reversals: int
    first_dip_alt_m: float | None  # the first minimum of altitude (a sim/event), if any
    flown_by_s: dict  # pilot id → sim time flown under its controls ("" : none yet)

    @property
    def time_of_flight_s(self) -> float:
        return self.t_end_s - self.t_start_s


def segments(fl: Flight) -> list[Segment]:
    """The flights of a log, split at the resets."""
    out: list[Segment] = []
    cur: dict | None = None

    def close(by_reset: bool) -> None:
        if cur is not None and cur["states"]:
            out.append(
                Segment(
                    len(out) + 1,
                    tuple(cur["states"]),
                    tuple(cur["events"]),
                    tuple(cur["guidance"]),
                    tuple(cur["footprints"]),
                    by_reset,
                )
            )

    fresh = lambda: {"states": [], "events": [], "guidance": [], "footprints": []}
    cur = fresh()
    for topic, _, _, msg in fl.records:
        if topic == "sim/event":
            # the sim may publish the fresh flight's first state before its reset event
            # (the event names the step after it): that flight has already begun
            if msg.event == "reset" and any(s.step > msg.step for s in cur["states"]):
                close(True)
                cur = fresh()
            cur["events"].append(msg)
        elif topic == "sim/state":
            last = cur["states"][-1] if cur["states"] else None
            if last is not None and msg.step < last.step:  # a reset without its event
                close(True)
                cur = fresh()
            cur["states"].append(msg)
        elif topic == "guidance/command":
            cur["guidance"].append(msg)
        elif topic == "guidance/footprint":
            cur["footprints"].append(msg)
    close(False)
    return out


def _limit_score(name, unit, limit, t_s, values) -> LimitScore:
    i = int(np.argmax(values))
    near = over = 0.0
    if limit:
        meter = NearLimit(limit, NEAR_FRACTION)
        for t, v in zip(t_s, values):
            meter.update(float(t), float(v))
        near, over = meter.near_s, meter.over_s
    return LimitScore(name, unit, limit or None, float(values[i]), float(t_s[i]), near, over)


def bank_reversals(bank_deg) -> int:
    """Changes of sign of σ, ignoring σ within REVERSAL_DEADBAND_DEG of zero."""
    b = np.asarray(bank_deg, dtype=float)
    signs = np.sign(b[np.abs(b) >= REVERSAL_DEADBAND_DEG])
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def _outcome(seg: Segment) -> str:
    for e in reversed(seg.events):
        if e.event in m.TERMINAL_EVENTS:
            return m.TERMINAL_EVENTS[e.event]
        if e.event == "aborted":
            return "aborted"
    if seg.ended_by_reset:
        return "reset"
    return "ended" if seg.states[-1].phase == "ended" else "flying"


def _flown_by(states, t_s) -> dict:
    out: dict[str, float] = {}
    for a, b, dt in zip(states[:-1], states[1:], np.diff(t_s)):
        # the interval to state b was flown under the control b names (in effect before it)
        out[b.control_pilot_id] = out.get(b.control_pilot_id, 0.0) + float(dt)
    return out


def miss_parts(last: m.SimState, destination, radius_m: float) -> tuple:
    """(along, across) of the last position against the destination, in m, along the
    ground track at the end (+: long) and across it (+: right); (None, None) without one."""
    if destination is None:
        return None, None
    frame = TrackOrigin(last.lat_deg, last.lon_deg, last.heading_deg, radius_m)
    ahead_km, right_km = frame.km(*destination)[0]
    return -1e3 * float(ahead_km), -1e3 * float(right_km)


def score(seg: Segment, limits: Limits, destination=None) -> SegmentScore:
    """The figures of one flight against the scenario's limits; destination (lat_deg,
    lon_deg) for the miss's parts."""
    st = seg.states
    t = np.array([s.t_ns for s in st], dtype=float) * 1e-9
    col = lambda name: np.array([getattr(s, name) for s in st], dtype=float)
    dip = next((e.value for e in seg.events if e.event == "first_dip"), None)
    last = st[-1]
    along_cross = miss_parts(last, destination, limits.radius_m)
    return SegmentScore(
        index=seg.index,
        outcome=_outcome(seg),
        t_start_s=float(t[0]),
        t_end_s=float(t[-1]),
        steps=len(st),
        paused_states=sum(1 for s in st if s.paused),
        miss_m=last.range_to_go_m,
        **dict(zip(("miss_along_m", "miss_cross_m"), along_cross)),
        final_alt_m=last.alt_m,
        final_speed_mps=last.speed_mps,
        range_m=last.range_m,
        load=_limit_score("load", "g", limits.load_g, t, col("load_g")),
        heat_rate=_limit_score("heat rate", "W/m²", limits.heat_wpm2, t, col("heat_rate_wpm2")),
        temperature=_limit_score("temperature", "K", limits.temp_k, t, col("rad_eq_temp_k")),
        peak_heatsink_temp_k=float(col("heatsink_temp_k").max()),
        heat_load_jpm2=last.heat_load_jpm2,
        bank_reversals=bank_reversals(col("bank_deg")),
        first_dip_alt_m=dip,
        flown_by_s=_flown_by(st, t),
    )
