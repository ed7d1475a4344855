"""The sim node: a fixed-rate loop that steps `Simulation` and talks zenoh.

Thin by design: it parses its config, wires the topics of contract.messages,
and runs the loop; the physics is `simnode.sim.simulation.Simulation`, the control rules
`simnode.sim.control.ControlGate`, the clock `simnode.sim.clock.TickClock`.

Per tick: apply the latest accepted control (it applies from the next step),
advance one tick (or not, when paused), publish the located events and the
state. In lockstep the node publishes state k and steps only when the pilot's
control answering k has arrived (deterministic, as fast as the loop allows);
a missing reply is a clear error, not a hang.
"""

from __future__ import annotations

import collections
import gc
import json
import queue
import sys
import threading
import time

import msgspec
import zenoh

from contract import bus
from contract import messages as M
from contract.node import Node, NodeConfig
from simnode.scenario import Scenario, ScenarioError, load
from simnode.sim.clock import TickClock, parse_clock
from simnode.sim.control import Authority, ControlGate
from simnode.sim.simulation import Simulation

# lockstep: the pilot holding control gone this long (a lease's rebuild) ends the session
PILOT_GONE_GRACE_S = 1.0
# lockstep: a state unanswered this long is published again
LOCKSTEP_RESEND_S = 1.0
EVENT_HISTORY = 10_000  # events kept for late joiners (queryable sim/event)
EVENTS_PER_S_MAX = 20  # rejected/clamped control events published at most this often
STATE_TIMES_KEPT = 512  # steps whose publication times are kept for the round trip


def node_config(args, **kw) -> NodeConfig:
    """The sim's `Node`: it publishes sim/status (not node/status) and watches no sim."""
    return NodeConfig.from_args("sim", args, status=False, watch_sim=False, **kw)


class SimNode:
    """The sim on a `Node` (opened with `node_config`)."""

    def __init__(
        self,
        node: Node,
        scenario: Scenario,
        clock: str = "realtime",
        authority: str | None = None,
        wait_for=(),
        wait_timeout_s: float = 20.0,
        pilot_timeout_s: float = 1.0,
        lockstep_timeout_s: float = M.LOCKSTEP_TIMEOUT_S,
        log=print,
        autopilot_id: str | None = None,
        on_pilot_lost: str = "hold",
    ):
        self.node = node
        self.scenario = scenario
        self.session_id = node.session
        self.clock_text = clock
        self.mode, self.factor = parse_clock(clock)
        self._period_s = 1.0 / (scenario.rate_hz * self.factor)
        self.sim = Simulation(scenario)
        # load the compiled kernels now, not on the first tick of the clock
        Simulation(scenario).tick()
        v = scenario.model.vehicle
        self.gate = ControlGate((v.alpha_min_deg, v.alpha_max_deg), v.bank_max_deg, authority)
        self.auth = Authority(authority, autopilot_id, on_pilot_lost)
        self.wait_for = [w for w in wait_for if w]
        self.wait_timeout_s = wait_timeout_s
        self.pilot_timeout_s = pilot_timeout_s
        self.lockstep_timeout_s = lockstep_timeout_s
        self.node_id = node.node_id
        self.log = log
        self.epoch_ns = time.time_ns()
        self._lock = threading.Condition()
        self._answered_step = -1
        self._last_control_wall = time.monotonic()
        self._pending_events: collections.deque = collections.deque()
        self._commands_rejected: collections.Counter = collections.Counter()
        self._event_log: collections.deque = collections.deque(maxlen=EVENT_HISTORY)
        self._commands: queue.Queue = queue.Queue()
        self._alive: dict[str, set[str]] = collections.defaultdict(set)
        self._seen_pilots: set[str] = set()
        self._event_budget = [time.monotonic(), 0]
        self._stop = node.stop
        self.paused = False
        self._single_step = False
        self.pilot_silent = False
        self._applied_seq = None
        self.resent = 0  # lockstep states published again, unanswered
        # real time: when each recent step's state went out, for the round trip of the
        # control that answers it (a ring by step: a control answers a recent state)
        self._sent_wall = [(-1, 0.0)] * STATE_TIMES_KEPT
        self._round_trips: collections.deque = collections.deque(maxlen=M.ROUND_TRIP_WINDOW)
        self.controls_late = 0
        self.abort: dict | None = None  # why the session ended early (node, step, reason)
        self._z = node.z
        self._declare()

    # -- wiring ----------------------------------------------------------------
    def _declare(self):
        s, z = self.session_id, self._z
        block = zenoh.CongestionControl.BLOCK
        self._pub = {
            name: z.declare_publisher(M.TOPICS[name].key(s), congestion_control=block)
            for name in ("sim/state", "sim/event", "sim/status")
        }
        self._subs = [
            z.declare_subscriber(M.TOPICS["pilot/control"].key(s), self._on_control),
            z.declare_subscriber(M.TOPICS["sim/command"].key(s), self._on_command),
            z.liveliness().declare_subscriber(
                f"{M.PREFIX}/{s}/alive/**", self._on_alive, history=True
            ),
        ]
        self._queryable = z.declare_queryable(M.TOPICS["sim/scenario"].key(s), self._on_query)
        # the events so far, for a node that (re)joins late: a restarted recorder logs the
        # loss and the return of the one before it
        self._history = z.declare_queryable(M.TOPICS["sim/event"].key(s), self._on_history_query)
        self.node.announce()

    def _on_query(self, query):
        info = self.scenario.info(self.epoch_ns)
        if self.mode == "lockstep":
            info = msgspec.structs.replace(info, lockstep_timeout_s=float(self.lockstep_timeout_s))
        query.reply(query.key_expr, M.encode(info))

    def _on_history_query(self, query):
        for payload in list(self._event_log):
            query.reply(query.key_expr, payload)

    def _on_control(self, sample):
        payload = sample.payload.to_bytes()
        with self._lock:
            # a control answering a step the sim has not published is refused in every
            # clock (after a reset: the answer to a state of the old path); in real time
            # an answer to an earlier step is the pilot's latest word, and taken
            d = self.gate.submit(payload, self.sim.tick_index, late_ok=self.mode != "lockstep")
            if d.accepted:
                self._answered_step = max(self._answered_step, d.msg.step)
                self._last_control_wall = time.monotonic()
                self._lock.notify_all()
                if self.mode != "lockstep":
                    self._time_answer(d.msg.step, self._last_control_wall)
        if not d.accepted and d.reason != "repeat":
            self._note("control_rejected", detail=f"{d.reason}: {d.detail}"[:300], limited=True)
        elif d.reason == "clamped":
            self._note("control_clamped", detail=d.detail, limited=True)

    def _time_answer(self, step: int, now: float) -> None:
        """The round trip of the state `step` answered; late beyond one tick period."""
        k, sent = self._sent_wall[step % STATE_TIMES_KEPT] if step >= 0 else (-1, 0.0)
        if k != step:
            return
        rtt = now - sent
        self._round_trips.append(rtt)
        if rtt > self._period_s:
            self.controls_late += 1

    def _round_trip_ms(self) -> dict:
        with self._lock:
            in_order = list(self._round_trips)
        if not in_order:
            return {}
        rtts = sorted(in_order)
        # jitter as RFC 3550 has it: the mean change from one round trip to the next
        steps = [abs(b - a) for a, b in zip(in_order, in_order[1:])]
        jitter = sum(steps) / len(steps) if steps else 0.0
        pick = lambda q: 1e3 * rtts[min(len(rtts) - 1, int(q * len(rtts)))]
        return {
            "round_trip_p50_ms": pick(0.5),
            "round_trip_p99_ms": pick(0.99),
            "round_trip_max_ms": 1e3 * rtts[-1],
            "round_trip_jitter_ms": 1e3 * jitter,
        }

    def _on_command(self, sample):
        try:
            cmd = M.decode("sim/command", sample.payload.to_bytes())
        except M.MessageError as e:
            self._commands_rejected[e.reason] += 1
            self._note("command_rejected", detail=str(e)[:300], limited=True)
            return
        self._commands.put(cmd)

    def _on_alive(self, sample):
        parts = str(sample.key_expr).split("/")
        if len(parts) < 5:
            return
        role, nid = parts[3], parts[4]
        joined = sample.kind == zenoh.SampleKind.PUT
        with self._lock:
            (self._alive[role].add if joined else self._alive[role].discard)(nid)
            if joined and role == "pilot":
                self._seen_pilots.add(nid)
            self._lock.notify_all()
        if role == "sim":
            return
        self._note(f"{role}_{'joined' if joined else 'lost'}", detail=nid)
        if role != "pilot":
            return
        with self._lock:
            was_holder = nid == self.auth.holder
            if joined:
                self.auth.joined(nid)
                changed = False
            else:
                changed = self.auth.lost(nid)
                self.gate.handover(self.auth.holder)
        if changed:
            self._note("authority", detail=self.auth.holder or "")
            self._note(
                "control_returned", detail=f"pilot {nid} lost; control to {self.auth.holder}"
            )
        elif was_holder and not joined:
            # the holder left and the session holds: its last command stays in force
            self._note("control_held", detail=f"pilot {nid} lost; holding its last command")

    def _note(self, event: str, value: float = 0.0, detail: str = "", limited: bool = False):
        if limited:
            now = time.monotonic()
            t0, n = self._event_budget
            if now - t0 >= 1.0:
                self._event_budget[:] = [now, 0]
            elif n >= EVENTS_PER_S_MAX:
                return  # still counted in the gate and in sim/status
            self._event_budget[1] += 1
        self._pending_events.append((event, value, detail))

    # -- publishing ------------------------------------------------------------
    def _t_ns(self) -> int:
        return round(self.sim.t_s * 1e9)

    def _publish_state(self):
        seq = self._applied_seq if self._applied_seq is not None else -1
        k = self.sim.tick_index
        msg = M.encode(self.sim.state_message(self.paused, seq, self._applied_id or ""))
        # before the put: on loopback the answer may come back before put() returns
        self._sent_wall[k % STATE_TIMES_KEPT] = (k, time.monotonic())
        self._pub["sim/state"].put(msg)

    def _publish_event(self, event, value=0.0, detail="", t_ns=None):
        msg = M.make(
            M.SimEvent,
            step=self.sim.tick_index,
            t_ns=self._t_ns() if t_ns is None else t_ns,
            event=event,
            value=float(value),
            detail=detail,
        )
        payload = M.encode(msg)
        self._event_log.append(payload)
        self._pub["sim/event"].put(payload)

    def _flush_notes(self):
        while self._pending_events:
            self._publish_event(*self._pending_events.popleft())

    def _publish_status(self, clock: TickClock, wall0: float):
        p50, p99, mx = clock.jitter_ms()
        wall = time.perf_counter() - wall0
        g = self.gate
        with self._lock:
            pilots = sorted(self._alive.get("pilot", ()))
        msg = M.make(
            M.SimStatus,
            step=self.sim.tick_index,
            t_ns=self._t_ns(),
            clock=self.clock_text,
            rate_hz=self.scenario.rate_hz,
            paused=self.paused,
            overruns=clock.overruns,
            jitter_p50_ms=p50,
            jitter_p99_ms=p99,
            jitter_max_ms=mx,
            real_time_factor=self.sim.t_s / wall if wall > 0 else 0.0,
            controls_accepted=g.accepted,
            controls_rejected=g.rejected,
            controls_clamped=g.clamped,
            rejected_by_reason={
                **g.rejected_by_reason,
                **{f"sim/command {r}": n for r, n in self._commands_rejected.items()},
            },
            pilot_id=g.authority,
            pilots=pilots,
            pilot_silent=self.pilot_silent,
            controls_late=self.controls_late,
            **self._round_trip_ms(),
        )
        self._pub["sim/status"].put(M.encode(msg))
        return msg

    # -- the loop --------------------------------------------------------------
    def _wait_for_nodes(self) -> bool:
        deadline = time.monotonic() + self.wait_timeout_s
        with self._lock:
            while not all(self._has_joined(w) for w in self.wait_for):
                left = deadline - time.monotonic()
                if left <= 0 or self._stop.is_set():
                    return False
                self._lock.wait(min(left, 0.1))
        time.sleep(0.05)  # let their subscriptions settle on our side
        return True

    def _has_joined(self, want: str) -> bool:
        """`role` (any node of it) or `role/id` (that node) has its token up."""
        role, _, nid = want.partition("/")
        alive = self._alive.get(role, ())
        return nid in alive if nid else bool(alive)

    def _handle_commands(self):
        while True:
            try:
                cmd = self._commands.get_nowait()
            except queue.Empty:
                return
            with self._lock:
                allowed = self.auth.may_command(cmd.pilot_id, cmd.action, cmd.target)
            if not allowed:
                self._commands_rejected["no_authority"] += 1
                self._note(
                    "command_rejected",
                    detail=f"{cmd.action} from {cmd.pilot_id!r}: no authority",
                    limited=True,
                )
                continue
            if cmd.action == "pause":
                self.paused = True
            elif cmd.action == "resume":
                self.paused = False
            elif cmd.action == "step":
                self._single_step = True
            elif cmd.action == "reset":
                with self._lock:
                    self.sim.reset()
                    self._answered_step = -1
                    self.gate._last_seq.clear()
                    self.gate.latest = None
                    self._applied_seq = self._applied_id = None
            elif cmd.action == "stop":
                self._stop.set()
            elif cmd.action == "handover":
                with self._lock:
                    changed = self.auth.handover(cmd.pilot_id, cmd.target or None)
                    self.gate.handover(self.auth.holder)
                if changed:
                    self._note("authority", detail=self.auth.holder or "")
            self._note(
                cmd.action,
                detail=f"by {cmd.pilot_id}"
                + (f" to {cmd.target}" if cmd.action == "handover" else ""),
            )

    def _apply_control(self):
        with self._lock:
            msg = self.gate.latest
        if msg is None or msg.seq == self._applied_seq and msg.pilot_id == self._applied_id:
            return
        # recorded in every sim/state (control_seq, control_pilot_id): resim applies the
        # very same message at the very same step
        self._applied_seq, self._applied_id = msg.seq, msg.pilot_id
        self.sim.command(msg.alpha_deg, msg.bank_deg, msg.jettison)

    _applied_id = None

    def _await_answer(self, k: int) -> bool:
        """Lockstep: wait for the control answering step k. False: stopped, or the
        session is aborted (`self.abort`: the pilot is gone, or silent past the
        timeout), said in one line and a sim/event `aborted`."""
        deadline = time.monotonic() + self.lockstep_timeout_s
        resend = time.monotonic() + LOCKSTEP_RESEND_S
        gone_since = None
        with self._lock:
            while self._answered_step < k and not self._stop.is_set():
                now = time.monotonic()
                holder = self.gate.authority
                # gone: seen and lost (a pilot that has not joined yet may still come)
                gone = holder is None or (
                    holder in self._seen_pilots and holder not in self._alive.get("pilot", ())
                )
                gone_since = (gone_since or now) if gone else None
                if gone_since is not None and now - gone_since > PILOT_GONE_GRACE_S:
                    why = (
                        "nobody holds control authority"
                        if holder is None
                        else f"pilot {holder!r} is gone (its liveliness token was lost)"
                    )
                    self._abort("pilot" if holder is None else f"pilot {holder}", k, "gone", why)
                    return False
                if now >= deadline:
                    self._abort(
                        f"pilot {holder}",
                        k,
                        "silent",
                        f"no control from pilot {holder!r} within {self.lockstep_timeout_s:g} s",
                    )
                    return False
                if now >= resend:
                    # a state published before a late joiner's subscription reached us is
                    # lost to it: say it again (a pilot answers a state the same way twice)
                    self._publish_state()
                    self.resent += 1
                    resend = now + LOCKSTEP_RESEND_S
                self._lock.wait(min(deadline - now, 0.05))
            return self._answered_step >= k

    def _abort(self, node: str, step: int, reason: str, why: str) -> None:
        line = f"lockstep aborted at step {step}: {why}"
        self.abort = {"node": node, "step": step, "reason": reason, "detail": line}
        self.log(f"sim: {line}", file=sys.stderr)
        self._pending_events.append(("aborted", float(step), line))

    def run(self) -> int:
        """Fly to the end. Returns the exit code: 0 done, 3 a node in --wait-for did not
        join, 4 lockstep aborted (the pilot gone or silent; `self.abort` says which)."""
        if self.wait_for and not self._wait_for_nodes():
            with self._lock:
                missing = [r for r in self.wait_for if not self._has_joined(r)]
            line = (
                f"{', '.join(missing)} did not join session {self.session_id!r} "
                f"within {self.wait_timeout_s:g} s"
            )
            self.abort = {
                "node": ", ".join(missing),
                "step": 0,
                "reason": "not_joined",
                "detail": line,
            }
            self.log(f"sim: {line}", file=sys.stderr)
            return 3
        lockstep = self.mode == "lockstep"
        # What is alive now (numba, the kernels, zenoh: ~110k objects) lives for the whole
        # run: out of the collector's reach, a full collection in the loop takes 0.06 ms,
        # not the 20-27 ms measured here, more than a 50 Hz tick (an overrun, every time
        # the generation-2 threshold trips)
        gc.collect()
        gc.freeze()
        clock = TickClock(self.scenario.rate_hz, self.factor, lockstep)
        wall0 = time.perf_counter()
        next_status = wall0 + 1.0
        for e in self.sim.events:
            self._publish_event(e["event"], e["value"], t_ns=round(e["t_s"] * 1e9))
        # who flies, from t = 0 (sim/status repeats it every second for late joiners)
        self._publish_event("authority", detail=self.auth.holder or "")
        self._publish_state()
        code = 0
        while not self._stop.is_set():
            if not lockstep:
                # wait first, then take the commands: a reset is then applied with nothing
                # between it and the next tick, so a pilot's answer to the last state before
                # the reset (in flight during the wait) cannot land on the fresh start
                clock.wait()
            self._handle_commands()
            if lockstep:
                # what the commands changed goes out before the wait: a standby pilot
                # handed control answers only once the `authority` event has reached it
                self._flush_notes()
            stepping = not self.paused or self._single_step
            if lockstep and stepping:
                if not self._await_answer(self.sim.tick_index):
                    if self._stop.is_set() and self.abort is None:
                        break
                    code = 4
                    break
            elif not lockstep:
                silent = (
                    self.gate.authority is not None
                    and time.monotonic() - self._last_control_wall > self.pilot_timeout_s
                )
                if silent != self.pilot_silent:
                    self.pilot_silent = silent
                    self._note(
                        "pilot_silent" if silent else "pilot_heard",
                        detail=f"pilot {self.gate.authority}: "
                        + ("holding the last command" if silent else "commanding"),
                    )
            self._apply_control()
            if stepping:
                self._single_step = False
                for e in self.sim.tick():
                    self._publish_event(e["event"], e["value"], t_ns=round(e["t_s"] * 1e9))
            elif lockstep:
                time.sleep(0.005)
            self._flush_notes()
            self._publish_state()
            now = time.perf_counter()
            if now >= next_status:
                self._publish_status(clock, wall0)
                next_status = now + 1.0
            if self.sim.done:
                break
        self._flush_notes()
        self.final_status = self._publish_status(clock, wall0)
        time.sleep(0.2)  # let the last samples leave before the session closes
        return code

    def summary(self) -> dict:
        """The Simulation's summary; outcome "aborted" (and `abort`) when the session
        ended before the flight did."""
        s = self.sim.summary()
        s["abort"] = self.abort
        if self.abort is not None and s["outcome"] == "flying":
            s["outcome"] = "aborted"
        return s


def main(args) -> int:
    try:
        sc = load(args.scenario).with_rate(args.rate_hz)
        parse_clock(args.clock)
        Authority(args.authority or None, args.autopilot_id or None, args.on_pilot_lost)
    except (ScenarioError, ValueError) as e:
        print(f"reentry sim: {e}", file=sys.stderr)
        return 2
    # opened first: a signal during the warm-up (compiling the kernels takes seconds on a
    # cold cache) stops the node as promptly as one in flight
    with Node(node_config(args)) as bus_node:
        node = SimNode(
            bus_node,
            sc,
            args.clock,
            authority=args.authority or None,
            wait_for=[w for w in (args.wait_for or "").split(",") if w],
            wait_timeout_s=args.wait_timeout_s,
            pilot_timeout_s=args.pilot_timeout_s,
            lockstep_timeout_s=args.lockstep_timeout_s,
            autopilot_id=args.autopilot_id or None,
            on_pilot_lost=args.on_pilot_lost,
        )
        code = node.run()
    if args.json:
        s = node.summary()
        s["status"] = (
            {k: v for k, v in msgspec_builtins(node.final_status).items() if k != "schema_version"}
            if hasattr(node, "final_status")
            else None
        )
        print(json.dumps(s))
    return code


def msgspec_builtins(msg):
    return msgspec.to_builtins(msg)


def add_args(ap) -> None:
    ap.add_argument("scenario", help="scenario file or preset name")
    ap.add_argument("--rate-hz", type=float, help="control rate (default: the scenario's, 50)")
    ap.add_argument("--clock", default="realtime", help="realtime | scaled:N | lockstep")
    bus.add_bus_args(ap)
    ap.add_argument(
        "--authority", default="pilot-1", help="pilot id that holds control authority ('' for none)"
    )
    ap.add_argument(
        "--wait-for",
        default="",
        help="roles (or role/id) to wait for before t=0, e.g. pilot/pilot-1,recorder",
    )
    ap.add_argument(
        "--autopilot-id",
        default="",
        help="pilot id of the standby autopilot (control goes to it on hand-over "
        "or, with --on-pilot-lost autopilot, when the holder leaves)",
    )
    ap.add_argument(
        "--on-pilot-lost",
        default="hold",
        choices=("hold", "autopilot"),
        help="the holder's token gone: its last command holds, or the autopilot takes over",
    )
    ap.add_argument("--wait-timeout-s", type=float, default=20.0)
    ap.add_argument(
        "--pilot-timeout-s",
        type=float,
        default=1.0,
        help="real time: a pilot silent this long is flagged; its last command holds",
    )
    ap.add_argument(
        "--lockstep-timeout-s",
        type=float,
        default=M.LOCKSTEP_TIMEOUT_S,
        help="lockstep: end the session (outcome aborted, exit 4) when the pilot "
        "holding control sends no answer to a step for this long; pilots "
        "waiting on guidance give up at a fraction of it (sim/scenario says it)",
    )
    ap.add_argument("--json", action="store_true", help="print the summary as JSON at the end")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(prog="python -m simnode.sim")
    add_args(ap)
    sys.exit(main(ap.parse_args()))
