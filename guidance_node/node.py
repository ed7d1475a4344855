"""The guidance node: the live footprint and the recommended trim on the bus.

It configures itself from the sim's `sim/scenario` queryable, feeds every
`sim/state` to the predictor's density estimate (in order), and publishes
`guidance/command` (≥ 2 Hz in real time) and `guidance/footprint` (≥ 1 Hz).
In lockstep it is deterministic: it answers the states whose step is a
multiple of `--every-steps` (the command) and of `--footprint-every-steps`,
and the sim cannot pass such a step before the autopilot, which waits for
that command, has answered it.
"""
from __future__ import annotations

import queue
import signal
import sys
import threading
import time
import uuid

import zenoh

from reentry import bus
from reentry import messages as M
from reentry.health import InputHealth, StatusPublisher

from .footprint import footprint as make_footprint
from .predictor import Predictor
from .steering import steer

FLAG_SKIP, FLAG_LOAD, FLAG_HEAT, FLAG_NO_LANDING = 1, 2, 4, 8
# --mode: the steering mode of `steer` each guidance mode uses
STEER_MODES = {"wingrove": "auto", "predictor-corrector": "predictor_corrector"}


def scenario_from_bus(z, session: str, timeout_s: float = 30.0, health=None):
    """The sim's scenario, asked of its queryable until it answers."""
    from simnode.scenario import ScenarioError, parse
    key = M.TOPICS["sim/scenario"].key(session)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for reply in z.get(key, timeout=1.0):
            if reply.ok is None:
                continue
            # any peer may answer: take the first answer that is a valid scenario
            try:
                info = M.decode("sim/scenario", reply.ok.payload.to_bytes())
                return info, parse(info.toml, info.name).with_rate(info.rate_hz)
            except (M.MessageError, ScenarioError) as e:
                if health is not None:
                    health.refuse("sim/scenario", getattr(e, "reason", "bad_scenario"), str(e))
        time.sleep(0.1)
    raise TimeoutError(f"no sim answered {key} within {timeout_s:g} s")


def footprint_message(fp, step: int, t_ns: int) -> M.GuidanceFootprint:
    g = fp.grid
    flags = (g.skipped_out * FLAG_SKIP + g.over_load * FLAG_LOAD + g.over_heat * FLAG_HEAT
             + ~(g.landed | g.skipped_out) * FLAG_NO_LANDING)
    dest = fp.destination
    return M.make(M.GuidanceFootprint, step=step, t_ns=t_ns,
                  alphas_deg=[float(a) for a in fp.alphas_deg],
                  banks_deg=[float(b) for b in fp.banks_deg],
                  landing_lat_deg=g.lat_deg.tolist(), landing_lon_deg=g.lon_deg.tolist(),
                  peak_load_g=g.peak_load_g.tolist(), flags=[int(f) for f in flags],
                  boundary=[(float(a), float(b)) for a, b in fp.boundary],
                  destination_lat_deg=dest[0] if dest else None,
                  destination_lon_deg=dest[1] if dest else None,
                  destination_inside=(None if fp.destination_inside is None
                                      else bool(fp.destination_inside)),
                  current_lat_deg=float(fp.current["landing_lat_deg"]),
                  current_lon_deg=float(fp.current["landing_lon_deg"]),
                  density_factor=float(fp.density_factor), trajectories=int(fp.trajectories),
                  compute_ms=float(fp.compute_ms))


def command_message(s, step: int, t_ns: int) -> M.GuidanceCommand:
    f = float
    return M.make(M.GuidanceCommand, step=step, t_ns=t_ns, alpha_deg=f(s.alpha_deg),
                  bank_deg=f(s.bank_deg), mode=str(s.mode), reachable=bool(s.reachable),
                  converged=bool(s.converged), reason=s.reason and str(s.reason),
                  detail=str(s.detail), predicted_lat_deg=f(s.predicted_lat_deg),
                  predicted_lon_deg=f(s.predicted_lon_deg),
                  predicted_miss_m=f(s.predicted_miss_m), peak_load_g=f(s.peak_load_g),
                  peak_heat_rate_wpm2=f(s.peak_heat_rate_wpm2), time_to_go_s=f(s.time_to_go_s),
                  density_factor=f(s.density_factor), iterations=int(s.iterations),
                  trajectories=int(s.trajectories), compute_ms=f(s.compute_ms))


class GuidanceNode:
    def __init__(self, session="default", listen=(), connect=(), lockstep=False,
                 every_steps=20, footprint_every_steps=200, command_period_s=0.5,
                 footprint_period_s=1.0, lease_ms=None, node_id=None, mode="wingrove"):
        if mode not in STEER_MODES:
            raise ValueError(f"guidance mode {mode!r}: one of {', '.join(STEER_MODES)}")
        self.mode = mode
        self.session_id = session
        self.lockstep = lockstep
        self.every = max(1, every_steps)
        self.fp_every = max(1, footprint_every_steps)
        self.command_period_s = command_period_s
        self.footprint_period_s = footprint_period_s
        self.node_id = node_id or uuid.uuid4().hex[:8]
        self.done = threading.Event()
        self._states: queue.Queue = queue.Queue()
        self._z = bus.open_session(list(listen), list(connect), lease_ms)
        self.health = InputHealth("guidance", self.node_id)
        self.info, self.scenario = scenario_from_bus(self._z, session, health=self.health)
        self._status = StatusPublisher(self._z, session, self.health)
        self.predictor = Predictor(self.scenario)
        self.destination = self.scenario.destination
        block = zenoh.CongestionControl.BLOCK
        self._pub_cmd = self._z.declare_publisher(M.TOPICS["guidance/command"].key(session),
                                                  congestion_control=block, express=True)
        self._pub_fp = self._z.declare_publisher(M.TOPICS["guidance/footprint"].key(session),
                                                 congestion_control=block)
        self._sub = self._z.declare_subscriber(M.TOPICS["sim/state"].key(session), self._on_state)
        self._sim = bus.SimWatch(self._z, session)        # guidance ends with the sim
        self._token = self._z.liveliness().declare_token(M.alive_key(session, "guidance",
                                                                     self.node_id))
        self._last: tuple[float, float] | None = None
        self.cycles = 0
        self.failures = 0

    def _on_state(self, sample):
        st = self.health.decode("sim/state", sample.payload.to_bytes())
        if st is not None:
            self._states.put(st)

    def _command(self, st):
        if self.destination is None:
            return
        s = steer(self.predictor, st, self.destination, start=self._last,
                  mode=STEER_MODES[self.mode])
        if s.converged or s.reachable:
            self._last = (s.alpha_deg, s.bank_deg)
        self._pub_cmd.put(M.encode(command_message(s, st.step, st.t_ns)))
        self.cycles += 1

    def _footprint(self, st):
        fp = make_footprint(self.predictor, st, destination=self.destination)
        self._pub_fp.put(M.encode(footprint_message(fp, st.step, st.t_ns)))

    def _cycle(self, what, fn, st):
        try:
            fn(st)
        except Exception as e:          # noqa: BLE001 - one bad cycle must not end guidance
            self.failures += 1
            print(f"guidance: {what} for step {st.step} failed: {type(e).__name__}: {e}",
                  file=sys.stderr, flush=True)

    def run(self, stop: threading.Event) -> int:
        next_cmd = next_fp = 0.0
        while not stop.is_set() and not self._sim.gone():
            try:
                st = self._states.get(timeout=0.1)
            except queue.Empty:
                continue
            if st.phase == "ended":
                break
            self.predictor.update(st)
            if st.phase != "entry" or st.paused:
                continue
            if self.lockstep:
                if st.step % self.every == 0:
                    self._cycle("command", self._command, st)
                if st.step % self.fp_every == 0:
                    self._cycle("footprint", self._footprint, st)
                continue
            if not self._states.empty():
                continue            # behind: feed the estimate, answer the latest state
            now = time.monotonic()
            if now >= next_cmd:
                self._cycle("command", self._command, st)
                next_cmd = now + self.command_period_s
            if now >= next_fp:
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
