"""The guidance node: the live footprint and the recommended trim on the bus.

It configures itself from the sim's `sim/scenario` queryable and runs
`guidance.Guidance` on every `sim/state` (in order): it publishes
`guidance/command` and `guidance/footprint` at `--command-rate-hz` and
`--footprint-rate-hz` in real time (5 and 4 Hz by default; as fast as the latest
state allows when a cycle takes longer), in every phase (coast, entry, paused, the
end: `GuidanceCommand.reason` says which). In lockstep it is deterministic: it answers each state whose step is a
multiple of `--every-steps` (the command) and of `--footprint-every-steps`,
once, and the final state; the sim cannot pass such a step before the
autopilot, which waits for that command, has answered it.
"""

from __future__ import annotations

import queue
import sys
import threading
import time

from contract import bus
from contract import messages as M
from contract.node import Node, NodeConfig, add_guidance_rate_args
from guidance_node.guidance import STEER_MODES, Guidance
from simnode.scenario import from_info


class GuidanceNode:
    """Guidance on a `Node`: configured from the sim's scenario, it answers its states."""

    def __init__(
        self,
        node: Node,
        lockstep=False,
        every_steps=20,
        footprint_every_steps=200,
        command_rate_hz=M.REALTIME_COMMAND_RATE_HZ,
        footprint_rate_hz=M.REALTIME_FOOTPRINT_RATE_HZ,
        mode="wingrove",
        scenario_timeout_s: float = 30.0,
    ):
        if mode not in STEER_MODES:
            raise ValueError(f"guidance mode {mode!r}: one of {', '.join(STEER_MODES)}")
        self.node = node
        self.mode = mode
        self.lockstep = lockstep
        self.command_period_s = 1.0 / command_rate_hz
        self.footprint_period_s = 1.0 / footprint_rate_hz
        self._states: queue.Queue = queue.Queue()
        self.info, self.scenario = node.scenario(
            scenario_timeout_s, accept=lambda i: (i, from_info(i))
        )
        self.guidance = Guidance(self.scenario, mode, every_steps, footprint_every_steps)
        self._pub_cmd = node.publisher("guidance/command", express=True)
        self._pub_fp = node.publisher("guidance/footprint")
        node.subscribe("sim/state", self._states.put)
        node.announce()
        self.cycles = 0
        self.failures = 0

    @property
    def predictor(self):
        return self.guidance.predictor

    def _command(self, st, paused=False):
        self._pub_cmd.put(M.encode(self.guidance.command(st, paused=paused)))
        self.cycles += 1

    def _footprint(self, st):
        self._pub_fp.put(M.encode(self.guidance.footprint(st)))

    def _cycle(self, what, fn, st, **kw):
        try:
            fn(st, **kw)
        except Exception as e:  # noqa: BLE001 - one bad cycle must not end guidance
            self.failures += 1
            print(
                f"guidance: {what} for step {st.step} failed: {type(e).__name__}: {e}",
                file=sys.stderr,
                flush=True,
            )

    def run(self, stop: threading.Event) -> int:
        next_cmd = next_fp = time.monotonic()
        g = self.guidance
        while not stop.is_set() and not self.node.sim_gone():
            try:
                st = self._states.get(timeout=0.1)
            except queue.Empty:
                continue
            g.observe(st)
            if st.phase == "ended":
                self._cycle("command", self._command, st)
                break
            if self.lockstep:
                due = g.due(st)
                if due.command:
                    self._cycle("command", self._command, st)
                if due.footprint:
                    self._cycle("footprint", self._footprint, st)
                continue
            if not self._states.empty():
                continue  # behind: feed the estimate, answer the latest state
            now = time.monotonic()
            if now >= next_cmd:
                self._cycle("command", self._command, st, paused=st.paused)
                next_cmd = _next_due(next_cmd, self.command_period_s, now)
            if now >= next_fp and not st.paused:
                self._cycle("footprint", self._footprint, st)
                next_fp = _next_due(next_fp, self.footprint_period_s, now)
        return 0


def _next_due(due: float, period_s: float, now: float) -> float:
    """On a fixed schedule, so that a cycle's own time does not lower the rate; after a
    pause or a cycle longer than the period, the schedule starts over from `now`
    instead of answering in a burst."""
    return due + period_s if due + period_s > now else now + period_s


def main(args) -> int:
    with Node(NodeConfig.from_args("guidance", args)) as node:
        try:
            g = GuidanceNode(
                node,
                args.lockstep,
                args.every_steps,
                args.footprint_every_steps,
                args.command_rate_hz,
                args.footprint_rate_hz,
                mode=args.mode,
            )
        except TimeoutError as e:
            print(f"reentry guidance: {e}", file=sys.stderr)
            return 3
        return g.run(node.stop)


def add_args(ap) -> None:
    bus.add_bus_args(ap)
    ap.add_argument(
        "--lockstep",
        action="store_true",
        help="answer fixed steps (deterministic), for a lockstep sim",
    )
    ap.add_argument(
        "--every-steps", type=int, default=20, help="lockstep: a command for every N-th step"
    )
    ap.add_argument(
        "--footprint-every-steps",
        type=int,
        default=200,
        help="lockstep: a footprint for every N-th step",
    )
    add_guidance_rate_args(ap)
    ap.add_argument(
        "--mode",
        default="wingrove",
        choices=tuple(STEER_MODES),
        help="guidance: wingrove (footprint + constant-trim steering, default) or "
        "predictor-corrector (bank profile corrected every cycle, "
        "guidance_node.fnpeg)",
    )


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m guidance_node.node")
    add_args(ap)
    sys.exit(main(ap.parse_args()))
