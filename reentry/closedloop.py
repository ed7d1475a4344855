"""A lockstep session in one process: the nodes' own objects, no bus.

`fly(scenario, pilot)` runs what `reentry run SCENARIO --clock lockstep
--pilot PILOT` runs, state for state, without processes or zenoh: the sim
node's `Simulation` and `ControlGate`, the guidance node's `Guidance`, and
the pilot node's pilot (`pilot_node.registry.from_spec`). Per step k, as the
nodes do in lockstep:

1. the sim publishes state k;
2. guidance observes it (its estimates) and, when due, answers it
   (`guidance/command`, and `guidance/footprint` if asked for);
3. the pilot answers state k (`pilot/control`, seq counting from 1), which the
   gate accepts, clamps or refuses, as the sim node's;
4. the sim applies the accepted control and ticks.

Messages go through the wire contract (`encode` / `decode`) as on the bus,
so a flight here equals the bus's bit for bit (tested). It is for flying many
scenarios quickly (the generated scenarios, `bench scenarios`), not instead
of the bus: the nodes, their timing and their faults are tested over zenoh.
"""

from __future__ import annotations

import collections
import time
from dataclasses import dataclass, field

from contract import messages as M
from guidance_node.guidance import Guidance
from pilot_node.registry import from_spec, needs_guidance
from simnode.sim.control import ControlGate
from simnode.sim.simulation import Simulation

PILOT_ID = "pilot-1"


@dataclass(frozen=True)
class Flight:
    """One closed-loop flight: the sim's summary and what went over the wire."""

    summary: dict
    commands: int  # guidance/command answers
    reasons: dict[str, int]  # their `reason` (None as "steered")
    last_command: M.GuidanceCommand | None
    controls_accepted: int
    controls_rejected: dict[str, int]
    pilot_holding_steps: int  # states answered with the pilot holding
    wall_s: float
    messages: dict[str, list] = field(default_factory=dict, repr=False)


def fly(
    scenario,
    pilot: str = "autopilot",
    mode: str = "wingrove",
    rate_hz: float | None = 10.0,
    footprints: bool = False,
    keep: bool = False,
    on_state=None,
) -> Flight:
    """Fly `scenario` closed loop in lockstep; see the module doc.

    pilot: a `--pilot` spec (hold, profile:FILE, autopilot, human-model[:...]);
    mode: the guidance mode (wingrove, predictor-corrector); footprints: also
    compute the footprints the node publishes (they do not change the flight);
    keep: keep every message by topic in `Flight.messages`;
    on_state(state): called with every state the sim publishes."""

    t0 = time.perf_counter()
    sc = scenario.with_rate(rate_hz) if rate_hz else scenario
    every = M.lockstep_every_steps(sc.rate_hz)
    guided = needs_guidance(pilot)
    the_pilot = from_spec(pilot, every if guided else None)
    guidance = (
        Guidance(sc, mode, every, M.lockstep_every_steps(sc.rate_hz, M.LOCKSTEP_FOOTPRINT_PERIOD_S))
        if guided
        else None
    )
    sim = Simulation(sc)
    v = sc.model.vehicle
    gate = ControlGate((v.alpha_min_deg, v.alpha_max_deg), v.bank_max_deg, PILOT_ID)
    kept: dict[str, list] = collections.defaultdict(list)
    reasons: collections.Counter = collections.Counter()
    applied = None
    seq = 0
    holding = 0
    last_cmd = None

    def wire(topic, msg):
        """Through the contract, as a node receives it."""
        out = M.decode(topic, M.encode(msg))
        if keep:
            kept[topic].append(out)
        return out

    while True:
        st = wire(
            "sim/state",
            sim.state_message(
                False,
                applied.seq if applied is not None else -1,
                applied.pilot_id if applied is not None else "",
            ),
        )
        if on_state is not None:
            on_state(st)
        if guidance is not None:
            guidance.observe(st)
            due = guidance.due(st)
            if due.command:
                last_cmd = wire("guidance/command", guidance.command(st))
                reasons[last_cmd.reason or "steered"] += 1
                the_pilot.on_message("guidance/command", last_cmd)
            if footprints and due.footprint:
                wire("guidance/footprint", guidance.footprint(st))
        if st.phase == "ended":
            break
        a, b, j = the_pilot.command(st)
        holding += int(getattr(the_pilot, "source", "").endswith(":holding"))
        seq += 1
        ctl = M.make(
            M.PilotControl,
            pilot_id=PILOT_ID,
            seq=seq,
            step=st.step,
            alpha_deg=a,
            bank_deg=b,
            jettison=j,
            source=getattr(the_pilot, "source", the_pilot.name),
        )
        gate.submit(M.encode(ctl), sim.tick_index)  # accepted: it is gate.latest
        if keep:
            kept["pilot/control"].append(ctl)
        msg = gate.latest
        if msg is not None and (
            applied is None or (msg.seq, msg.pilot_id) != (applied.seq, applied.pilot_id)
        ):
            applied = msg
            sim.command(msg.alpha_deg, msg.bank_deg, msg.jettison)
        sim.tick()
    return Flight(
        summary=sim.summary(),
        commands=sum(reasons.values()),
        reasons=dict(reasons),
        last_command=last_cmd,
        controls_accepted=gate.accepted,
        controls_rejected=dict(gate.rejected_by_reason),
        pilot_holding_steps=holding,
        wall_s=time.perf_counter() - t0,
        messages=dict(kept),
    )
