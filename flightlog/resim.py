"""`reentry resim`: fly a recorded session again from its inputs and compare.

    reentry resim FILE.mcap [--json]      exit 0: bit for bit, 1: it differs, 2: unusable log

The scenario is the TOML the log carries (sim/scenario, or the `scenario`
metadata), at the recorded control rate. The inputs are the recorded pilot
controls, applied at the steps the sim applied them: every sim/state (v2)
names the control whose command is in effect (`control_seq`,
`control_pilot_id`: applied before the tick that led to the state, or while
paused at it), so the replay applies that very message, clamped by the same
`ControlGate.clamp`, before the same tick — in lockstep and in real time alike.
Physics is `simnode.sim.simulation.Simulation`, the sim node's own, so a session
reproduces bit for bit: every recorded state is compared field by field with
the replayed one, and the report gives the largest position and speed
deviations (0.0 when exact).

The session's operations replay too:
- pause: states at the same step (dt = 0) are compared without a tick; a
  control applied while paused is applied there;
- single step while paused: one tick, as any other;
- reset: a `reset` sim/event (or the step going back) starts a new flight from
  the scenario's start; every segment is compared.

Where the log cannot say exactly, resim says so in `notes`:
- a control named by a state but missing from the log (or a v1 log, whose
  states name none): the command is taken from the state's alpha_cmd_deg /
  bank_cmd_deg (degrees → radians may differ by an ulp from the pilot's own
  value, and a commanded jettison is seen only as drag_body_attached);
- steps without a recorded state (a gap): ticked with the command in effect;
- a truncated log: compared up to the last state written;
- a log recorded with other physics (its `versions` metadata holds the hash of
  the model's sources, simnode/sources.py): a difference is the model's change.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass, field

from contract import messages as m
from flightlog.logtool import Flight, LogError, load
from flightlog.views import to_xyz
from simnode.scenario import ScenarioError, parse
from simnode.sim.control import ControlGate
from simnode.sim.simulation import Simulation
from simnode.sources import sources_digest


@dataclass
class ResimReport:
    file: str
    scenario: str = ""
    clock: str | None = None
    steps_compared: int = 0  # distinct (segment, step) pairs
    states_compared: int = 0  # every recorded state (paused ones repeat a step)
    identical_states: int = 0  # equal to the recorded state in every field
    exact: bool = False  # every state identical
    max_position_deviation_m: float = 0.0
    max_speed_deviation_mps: float = 0.0
    max_deviation_step: int | None = None
    first_difference: str | None = None  # the first state that differs, and in what
    segments: int = 0  # 1 + resets
    paused_states: int = 0
    gaps: int = 0  # steps ticked without a recorded state
    inputs_applied: int = 0  # recorded controls applied
    inputs_from_state: int = 0  # commands taken from a state's alpha/bank_cmd_deg
    controls_missing: int = 0  # named by a state, not in the log
    recorded_outcome: str | None = None
    resim_outcome: str | None = None
    complete: bool = True
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def recorded_scenario(fl: Flight):
    info = fl.scenario
    toml = info.toml if info is not None else fl.metadata.get("scenario", {}).get("toml")
    if not toml:
        raise LogError(
            f"{fl.path}: the log holds no scenario (no sim/scenario message, no "
            "scenario metadata): nothing to re-simulate from"
        )
    name = info.name if info is not None else fl.metadata["scenario"].get("name", "scenario")
    try:
        sc = parse(toml, f"{name} (from {fl.path})")
        if info is not None:
            sc = sc.with_rate(info.rate_hz)
    except ScenarioError as e:
        raise LogError(f"the recorded scenario does not load with this reentry: {e}") from None
    if info is not None and (sc.dt_s != info.dt_s or sc.seed != info.seed):
        raise LogError(
            f"{fl.path}: the recorded scenario gives dt {sc.dt_s} s / seed {sc.seed} "
            f"here, the session had dt {info.dt_s} s / seed {info.seed}: this reentry "
            "does not step it the same way"
        )
    return sc


def resim(fl: Flight) -> ResimReport:
    """Re-fly `fl` and compare; LogError if it cannot be done at all."""
    sc = recorded_scenario(fl)
    rep = ResimReport(fl.path, scenario=sc.name, complete=fl.report.complete)
    rep.notes += fl.notes()
    statuses = fl.of("sim/status")
    rep.clock = statuses[-1].clock if statuses else None
    veh = sc.model.vehicle
    gate = ControlGate((veh.alpha_min_deg, veh.alpha_max_deg), veh.bank_max_deg, None)
    radius = sc.model.planet.radius_m

    # the controls by identity, with their place in the file. An id recurs when a pilot
    # restarts, or numbers afresh after a reset: this flight's controls first (one may be
    # recorded just after the state that names it), then the one received last before
    # the state that names it
    controls: dict[tuple[str, int], list] = {}
    for i, (t, _, _, msg) in enumerate(fl.records):
        if t == "pilot/control":
            controls.setdefault((msg.pilot_id, msg.seq), []).append((i, msg))
    flight_start = 0  # the record where the flight being compared begins

    def control(cid, at):
        got = controls.get(cid)
        if not got:
            return None
        mine = [(i, c) for i, c in got if i >= flight_start] or got
        before = [c for i, c in mine if i <= at]
        return before[-1] if before else mine[0][1]

    sim = Simulation(sc)
    applied = None
    reset_pending = False
    seen_steps: set = set()
    first_state = True
    recorded_end = None
    jettison_warned = False

    def apply(st, at):
        nonlocal applied, jettison_warned
        if st.control_seq >= 0:
            cid = (st.control_pilot_id, st.control_seq)
            if cid == applied:
                return
            msg = control(cid, at)
            if msg is not None:
                msg, _ = gate.clamp(msg)
                sim.command(msg.alpha_deg, msg.bank_deg, msg.jettison)
                applied = cid
                rep.inputs_applied += 1
                return
            rep.controls_missing += 1
            applied = cid
        # no control to apply: the command the state says was in effect
        cur = sim.observe()
        if (st.alpha_cmd_deg, st.bank_cmd_deg) != (cur["alpha_cmd_deg"], cur["bank_cmd_deg"]):
            sim.command(st.alpha_cmd_deg, st.bank_cmd_deg)
            rep.inputs_from_state += 1
        if not st.drag_body_attached and cur["drag_body_attached"] and not jettison_warned:
            jettison_warned = True
            rep.notes.append(
                "a jettison that the log does not attribute to a control is "
                "left to the scenario (match point) or lost"
            )

    segment = 0
    for i, (t, _, _, msg) in enumerate(fl.records):
        if t == "sim/event":
            # the sim may publish the fresh flight's first state before its reset event
            # (the event names the step after it): that reset is already seen
            if msg.event == "reset" and sim.tick_index > msg.step:
                reset_pending = True
                flight_start = i
            elif msg.event in m.TERMINAL_EVENTS:
                recorded_end = m.TERMINAL_EVENTS[msg.event]
            continue
        if t != "sim/state":
            continue
        st = msg
        if first_state or reset_pending or st.step < sim.tick_index:
            if not reset_pending:
                flight_start = i
            if not first_state:
                sim = Simulation(sc)
                applied = None
                segment += 1
            first_state = reset_pending = False
            rep.segments += 1
        if st.step == sim.tick_index:
            apply(st, i)  # the start, or paused at this step
        else:
            gap = st.step - sim.tick_index - 1
            while gap > 0 and not sim.done:  # steps the log has no state of
                sim.tick()
                rep.gaps += 1
                gap -= 1
            apply(st, i)
            if not sim.done:
                sim.tick()
        got = sim.state_message(st.paused, st.control_seq, st.control_pilot_id)
        rep.states_compared += 1
        rep.paused_states += st.paused
        seen_steps.add((segment, st.step))
        if got == st:
            rep.identical_states += 1
            continue
        if rep.first_difference is None:
            diff = [f for f in m.SimState.__struct_fields__ if getattr(got, f) != getattr(st, f)]
            rep.first_difference = (
                f"step {st.step} (segment {segment + 1}): "
                + ", ".join(diff[:6])
                + (" ..." if len(diff) > 6 else "")
            )
        a = to_xyz(st.lat_deg, st.lon_deg, st.alt_m, radius)
        b = to_xyz(got.lat_deg, got.lon_deg, got.alt_m, radius)
        dpos = math.dist(a, b) * 1e6  # to_xyz is in Mm
        dv = abs(got.speed_mps - st.speed_mps)
        if dpos > rep.max_position_deviation_m or dv > rep.max_speed_deviation_mps:
            rep.max_deviation_step = st.step
        rep.max_position_deviation_m = max(rep.max_position_deviation_m, dpos)
        rep.max_speed_deviation_mps = max(rep.max_speed_deviation_mps, dv)
    if rep.states_compared == 0:
        raise LogError(
            f"{fl.path}: no sim/state in the log to compare with"
            + (f" ({fl.report.skipped()})" if fl.report.undecodable else "")
        )
    rep.steps_compared = len(seen_steps)
    rep.exact = rep.identical_states == rep.states_compared
    last = fl.of("sim/state")[-1]
    rep.recorded_outcome = recorded_end or ("ended" if last.phase == "ended" else "flying")
    rep.resim_outcome = sim.summary()["outcome"] if sim.done else "flying"
    if rep.segments > 1:
        rep.notes.append(f"{rep.segments - 1} reset(s): {rep.segments} flights compared")
    if rep.controls_missing:
        rep.notes.append(
            f"{rep.controls_missing} controls named by the states are not in the "
            "log: their commands were taken from alpha_cmd_deg / bank_cmd_deg"
        )
    elif rep.inputs_from_state:
        rep.notes.append(
            f"{rep.inputs_from_state} commands taken from the states' "
            "alpha_cmd_deg / bank_cmd_deg (the states name no control: a v1 log?)"
        )
    if rep.gaps:
        rep.notes.append(
            f"{rep.gaps} steps had no recorded state: ticked with the command in effect"
        )
    rep.notes += _physics_note(fl.metadata.get("versions", {}).get("physics"), rep.exact)
    return rep


def _physics_note(recorded: str | None, exact: bool) -> list[str]:
    """What to read into a difference when the log was recorded with other physics."""
    ours = sources_digest()
    if recorded is None:
        return (
            []
            if exact
            else [
                "the log does not say which physics recorded it (a recorder "
                "older than the physics hash): a difference may be a "
                "change of the model"
            ]
        )
    if recorded != ours:
        return [
            f"recorded with other physics (sources {recorded}, these are {ours}): a "
            "difference is the change of the model, not of the inputs"
        ]
    return []


def print_report(r: ResimReport, out=None) -> None:
    p = lambda *a: print(*a, file=out or sys.stdout)
    verdict = "EXACT (bit for bit)" if r.exact else "DIFFERS"
    p(f"resim           {r.file}: {r.scenario}, clock {r.clock or '?'}")
    p(
        f"result          {verdict}: {r.identical_states} of {r.states_compared} states identical "
        f"({r.steps_compared} steps, {r.segments} flight(s), {r.paused_states} paused states)"
    )
    p(
        f"max deviation   position {r.max_position_deviation_m:.6g} m, speed "
        f"{r.max_speed_deviation_mps:.6g} m/s"
        + (f" (at step {r.max_deviation_step})" if r.max_deviation_step is not None else "")
    )
    if r.first_difference:
        p(f"first differs   {r.first_difference}")
    p(
        f"inputs          {r.inputs_applied} recorded controls applied at their steps"
        + (f", {r.inputs_from_state} commands from the states" if r.inputs_from_state else "")
    )
    p(f"outcome         recorded {r.recorded_outcome}, re-simulated {r.resim_outcome}")
    for n in r.notes:
        p(f"note: {n}")


def add_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("file", help="flight log (.mcap) written by `reentry record`")
    ap.add_argument("--json", action="store_true", help="print one JSON object")


def main(args: argparse.Namespace) -> int:
    try:
        r = resim(load(args.file))
    except LogError as e:
        print(f"reentry resim: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(r.to_dict()))
    else:
        print_report(r)
    return 0 if r.exact else 1
