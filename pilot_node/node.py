"""The scripted pilot node: answers every sim/state with a pilot/control.

It answers from zenoh's callback thread (the lowest latency: lockstep waits
on this round trip), holds a liveliness token, and ends with the entry.

`--standby`: it stays silent until the sim hands it control (sim/event
`authority` naming it, or sim/status `pilot_id`), then takes over bumplessly
(`pilots.Bumpless`) and goes quiet again when control moves on: the standby
autopilot of `reentry fly`.
"""

from __future__ import annotations

import queue
import sys
import threading
import time

from contract import bus
from contract import messages as M
from contract.node import Node, NodeConfig
from pilot_node.pilots import AutopilotPilot, Bumpless
from pilot_node.registry import from_spec
from simnode.profile import ProfileError


def waiting_autopilot(pilot) -> AutopilotPilot | None:
    """The AutopilotPilot inside a pilot (itself, a Bumpless's, a human model's guide)
    whose lockstep wait must be derived from the sim's timeout; None if there is none."""
    seen = 0
    while pilot is not None and seen < 4:
        if isinstance(pilot, AutopilotPilot):
            return pilot if pilot.every else None
        pilot = getattr(pilot, "pilot", None) or getattr(pilot, "guide", None)
        seen += 1
    return None


class PilotNode:
    """A scripted pilot on a `Node` (its id is the node's): it answers every state."""

    def __init__(self, node: Node, pilot, standby=False):
        self.node = node
        self.standby = standby
        self.holds = not standby
        self.pilot = Bumpless(pilot) if standby else pilot
        self.pilot_id = node.node_id
        self.seq = 0
        self._last_step: int | None = None
        self._last_answer: bytes | None = None  # the control that answered _last_step
        self.done = threading.Event()
        self.last_state_wall = time.monotonic()
        self._pub = node.publisher("pilot/control", express=True)
        self._work: queue.Queue | None = None
        if getattr(pilot, "threaded", False):
            self._work = queue.Queue()
            threading.Thread(target=self._worker, daemon=True).start()
        for t in getattr(pilot, "subscriptions", ()):
            node.subscribe(t, self._on_extra(t))
        if standby:
            node.subscribe("sim/event", self._on_event, decode=False)
            node.subscribe("sim/status", self._on_status, decode=False)
        node.subscribe("sim/state", self._on_state)
        ap = waiting_autopilot(self.pilot)
        if ap is not None:
            threading.Thread(target=self._learn_timeout, args=(ap,), daemon=True).start()
        node.announce()

    def _learn_timeout(self, ap: AutopilotPilot) -> None:
        """Wait for guidance a fraction of the sim's own lockstep timeout (sim/scenario)."""
        try:
            info = self.node.scenario(timeout_s=60.0)
        except TimeoutError:
            return
        if info.lockstep_timeout_s is not None:
            ap.wait_s = M.guidance_wait_s(info.lockstep_timeout_s)

    def _on_extra(self, topic):
        return lambda msg: self.pilot.on_message(topic, msg)

    def _set_holder(self, holder):
        holds = holder == self.pilot_id
        if holds and not self.holds:
            self.pilot.engage()
        if holds != self.holds:
            self._last_answer = None  # a step answered before the hand-over is not ours now
        self.holds = holds

    def _on_event(self, sample):
        try:
            ev = M.decode("sim/event", sample.payload.to_bytes())
        except M.MessageError:
            return
        if ev.event == "authority":
            self._set_holder(ev.detail or None)

    def _on_status(self, sample):
        try:
            self._set_holder(M.decode("sim/status", sample.payload.to_bytes()).pilot_id)
        except M.MessageError:
            pass

    def _on_state(self, st):
        self.last_state_wall = time.monotonic()
        if st.phase == "ended":
            self.done.set()
            return
        if not self.holds:
            return
        if self._work is not None:
            self._work.put(st)
        else:
            self._answer(st)

    def _worker(self):
        while True:
            self._answer(self._work.get())

    def _answer(self, st):
        if st.step == self._last_step and self._last_answer is not None:
            # a state said again (a lockstep sim repeats one unanswered for a second; a
            # paused sim, its last): the same answer, under the same seq, so that a first
            # answer that was only slow leaves the flight as if the state came once
            self._pub.put(self._last_answer)
            return
        if self._last_step is not None and st.step < self._last_step:
            self.seq = 0  # the sim was reset: its gate forgot our sequence too
        self._last_step = st.step
        a, b, j = self.pilot.command(st)
        self.seq += 1
        self._last_answer = M.encode(
            M.make(
                M.PilotControl,
                pilot_id=self.pilot_id,
                seq=self.seq,
                step=st.step,
                alpha_deg=a,
                bank_deg=b,
                jettison=j,
                source=getattr(self.pilot, "source", self.pilot.name),
            )
        )
        self._pub.put(self._last_answer)

    def wait(self, timeout_s: float | None = None) -> bool:
        if self.node.sim_gone():  # the session ended, or its sim was killed
            self.done.set()
        return self.done.wait(timeout_s)


def main(args) -> int:
    try:
        pilot = from_spec(
            args.pilot, args.every_steps, log=lambda msg: print(msg, file=sys.stderr, flush=True)
        )
    except (ProfileError, ValueError) as e:
        print(f"reentry pilot: {e}", file=sys.stderr)
        return 2
    with Node(NodeConfig.from_args("pilot", args, node_id=args.pilot_id)) as node:
        p = PilotNode(node, pilot, standby=args.standby)
        while not node.stop.is_set() and not p.wait(0.1):
            pass
    return 0


def add_args(ap) -> None:
    ap.add_argument(
        "--pilot",
        default="hold",
        help="hold | profile:FILE | autopilot | human-model[:key=value,...]",
    )
    ap.add_argument(
        "--standby",
        action="store_true",
        help="send nothing until the sim hands this pilot control; take over bumplessly",
    )
    ap.add_argument("--pilot-id", default="pilot-1")
    ap.add_argument(
        "--every-steps",
        type=int,
        help="autopilot in lockstep: guidance answers every N-th step; wait for it",
    )
    bus.add_bus_args(ap)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m pilot_node.node")
    add_args(ap)
    sys.exit(main(ap.parse_args()))
