"""The guidance node: the live footprint and the recommended trim on the bus.

It configures itself from the sim's `sim/scenario` queryable and runs
`guidance.Guidance` on every `sim/state` (in order): it publishes
`guidance/command` (≥ 2 Hz in real time) and `guidance/footprint` (≥ 1 Hz),
in every phase (coast, entry, paused, the end: `GuidanceCommand.reason` says
which). In lockstep it is deterministic: it answers each state whose step is a
multiple of `--every-steps` (the command) and of `--footprint-every-steps`,
once, and the final state; the sim cannot pass such a step before the
autopilot, which waits for that command, has answered it.
"""
from __future__ import annotations

import queue
import signal
import sys
import threading
import time
import uuid

import zenoh

from contract import bus
from contract import messages as M
from contract.health import InputHealth, StatusPublisher

from guidance_node.guidance import (FLAG_HEAT, FLAG_LOAD, FLAG_NO_LANDING, FLAG_SKIP,  # noqa: F401
                       STEER_MODES, Guidance, command_message, footprint_message)


def scenario_from_bus(z, session: str, timeout_s: float = 30.0, health=None):
    """(ScenarioInfo, Scenario at its rate) of the session's sim, asked until it answers."""
    from simnode.scenario import parse
    got = bus.scenario_info(
        z, session, timeout_s,
        accept=lambda info: (info, parse(info.toml, info.name).with_rate(info.rate_hz)),
        on_refused=(lambda r, d: health.refuse("sim/scenario", r, d)) if health else None)
    if got is None:
        raise TimeoutError(f"no sim answered {M.TOPICS['sim/scenario'].key(session)} "
                           f"within {timeout_s:g} s")
    return got


class GuidanceNode:
    def __init__(self, session="default", listen=(), connect=(), lockstep=False,
                 every_steps=20, footprint_every_steps=200, command_period_s=0.5,
                 footprint_period_s=1.0, lease_ms=None, node_id=None, mode="wingrove"):
        if mode not in STEER_MODES:
            raise ValueError(f"guidance mode {mode!r}: one of {', '.join(STEER_MODES)}")
        self.mode = mode
        self.session_id = session
        self.lockstep = lockstep
        self.command_period_s = command_period_s
        self.footprint_period_s = footprint_period_s
        self.node_id = node_id or uuid.uuid4().hex[:8]
        self.done = threading.Event()
        self._states: queue.Queue = queue.Queue()
        self._z = bus.open_session(list(listen), list(connect), lease_ms)
        self.health = InputHealth("guidance", self.node_id)
        self.info, self.scenario = scenario_from_bus(self._z, session, health=self.health)
        self._status = StatusPublisher(self._z, session, self.health)
        self.guidance = Guidance(self.scenario, mode, every_steps, footprint_every_steps)
        block = zenoh.CongestionControl.BLOCK
        self._pub_cmd = self._z.declare_publisher(M.TOPICS["guidance/command"].key(session),
                                                  congestion_control=block, express=True)
        self._pub_fp = self._z.declare_publisher(M.TOPICS["guidance/footprint"].key(session),
                                                 congestion_control=block)
        self._sub = self._z.declare_subscriber(M.TOPICS["sim/state"].key(session), self._on_state)
        self._sim = bus.SimWatch(self._z, session)        # guidance ends with the sim
        self._token = self._z.liveliness().declare_token(M.alive_key(session, "guidance",
                                                                     self.node_id))
        self.cycles = 0
        self.failures = 0

    @property
    def predictor(self):
        return self.guidance.predictor

    def _on_state(self, sample):
        st = self.health.decode("sim/state", sample.payload.to_bytes())
        if st is not None:
            self._states.put(st)

    def _command(self, st, paused=False):
        self._pub_cmd.put(M.encode(self.guidance.command(st, paused=paused)))
        self.cycles += 1

    def _footprint(self, st):
        self._pub_fp.put(M.encode(self.guidance.footprint(st)))

    def _cycle(self, what, fn, st, **kw):
        try:
            fn(st, **kw)
        except Exception as e:          # noqa: BLE001 - one bad cycle must not end guidance
            self.failures += 1
            print(f"guidance: {what} for step {st.step} failed: {type(e).__name__}: {e}",
                  file=sys.stderr, flush=True)

    def run(self, stop: threading.Event) -> int:
        next_cmd = next_fp = 0.0
        g = self.guidance
        while not stop.is_set() and not self._sim.gone():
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
                continue            # behind: feed the estimate, answer the latest state
            now = time.monotonic()
            if now >= next_cmd:
                self._cycle("command", self._command, st, paused=st.paused)
                next_cmd = now + self.command_period_s
            if now >= next_fp and not st.paused:
                self._cycle("footprint", self._footprint, st)
                next_fp = time.monotonic() + self.footprint_period_s
        return 0

    def close(self):
        self._status.close()
        self._token.undeclare()
        self._z.close()


def main(args) -> int:
    try:
        node = GuidanceNode(args.session, args.listen, args.connect, args.lockstep,
                            args.every_steps, args.footprint_every_steps, lease_ms=args.lease_ms,
                            mode=getattr(args, "mode", "wingrove"))
    except TimeoutError as e:
        print(f"reentry guidance: {e}", file=sys.stderr)
        return 3
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    signal.signal(signal.SIGINT, lambda *a: stop.set())
    try:
        return node.run(stop)
    finally:
        node.close()


def add_args(ap) -> None:
    bus.add_bus_args(ap)
    ap.add_argument("--lockstep", action="store_true",
                    help="answer fixed steps (deterministic), for a lockstep sim")
    ap.add_argument("--every-steps", type=int, default=20,
                    help="lockstep: a command for every N-th step")
    ap.add_argument("--footprint-every-steps", type=int, default=200,
                    help="lockstep: a footprint for every N-th step")
    ap.add_argument("--mode", default="wingrove", choices=tuple(STEER_MODES),
                    help="guidance: wingrove (footprint + constant-trim steering, default) or "
                         "predictor-corrector (bank profile corrected every cycle, "
                         "guidance_node.fnpeg)")


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser(prog="python -m guidance_node.node")
    add_args(ap)
    sys.exit(main(ap.parse_args()))
