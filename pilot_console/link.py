"""The console's zenoh side: it hears the session and, holding control, flies it.

One zenoh peer per console. It keeps the latest of each topic (the display
redraws from them at its own rate, never per message), learns who holds
control from sim/event `authority` and sim/status `pilot_id`, and, while
this console holds control, answers every sim/state with a pilot/control
(seq increasing, step = -1: the console flies in real time) from zenoh's
thread. It holds a liveliness token `alive/pilot/<id>` (or
`alive/observer/<id>`) so the sim sees it come and go. An observer sends
nothing.
"""

from __future__ import annotations

import collections
import threading
import time
import uuid

import zenoh

from contract import bus
from contract import messages as M
from contract.node import Node, NodeConfig
from pilot_console.controls import Stick
from pilot_console.display import Limits, NearLimit, StrayWatch
from simnode.scenario import from_info


class ConsoleLink:
    def __init__(
        self,
        session: str,
        pilot_id: str | None = None,
        connect=(),
        listen=(),
        observer: bool = False,
        autopilot_id: str = "autopilot",
        lease_ms=None,
        guidance_expected: bool = True,
    ):
        self.session = session
        self.pilot_id = pilot_id or f"console-{uuid.uuid4().hex[:6]}"
        self.observer = observer
        self.autopilot_id = autopilot_id
        self.guidance_expected = guidance_expected
        self.stick = Stick()
        self.limits = Limits()
        self.scenario = None
        self.info = None
        self.lock = threading.Lock()
        self._send_lock = threading.Lock()
        self.state = self.status = self.footprint = self.command = None
        self.state_wall = self.command_wall = None
        self.events: collections.deque = collections.deque(maxlen=50)
        self.holder: str | None = None
        self.outcome: str | None = None
        self.note = ""
        self.load_time = NearLimit(self.limits.load_g)
        self.stray = StrayWatch()
        self.seq = 0
        self.sent = 0
        self.version = 0  # bumped on every update: the app redraws on change
        self._closed = False
        role = "observer" if observer else "pilot"
        # refused input is counted (node/status), not printed: the terminal is the display's
        self.node = Node(
            NodeConfig(
                role=role,
                node_id=self.pilot_id,
                session=session,
                listen=tuple(listen),
                connect=tuple(connect),
                lease_ms=lease_ms,
                watch_sim=False,
                signals=False,
            ),
            log=lambda msg: None,
        ).open()
        self._z = self.node.z
        self.health = self.node.health
        self._pub = self.node.publisher("pilot/control", express=True)
        self._cmd_pub = self.node.publisher("sim/command")
        for t in ("sim/state", "sim/event", "sim/status", "guidance/footprint", "guidance/command"):
            self.node.subscribe(t, getattr(self, "_on_" + t.replace("/", "_")))
        self.sim_alive: bool | None = None  # None: not seen yet
        self._sim_alive_sub = self._z.liveliness().declare_subscriber(
            f"{M.PREFIX}/{session}/alive/sim/*", self._on_sim_alive, history=True
        )
        self._fetcher = threading.Thread(target=self._fetch_scenario, daemon=True)
        self._fetcher.start()
        self.node.announce()

    # -- receiving -------------------------------------------------------------
    def _fetch_scenario(self):
        got = bus.scenario_info(
            self._z,
            self.session,
            float("inf"),
            accept=lambda info: (info, from_info(info)),
            stop=lambda: self._closed,
        )
        if got is None:
            return
        info, sc = got
        with self.lock:
            self.info, self.scenario = info, sc
            self.limits = Limits.of(sc)
            self.load_time.limit = self.limits.load_g
            self.stick.set_limits(self.limits.alpha_range_deg, self.limits.bank_max_deg)
            self.version += 1

    def _on_sim_alive(self, sample):
        with self.lock:
            self.sim_alive = sample.kind == zenoh.SampleKind.PUT
            self.version += 1

    def _on_sim_state(self, st):
        with self.lock:
            if self.state is not None and st.t_ns < self.state.t_ns:
                self.outcome = None  # reset: flying again, from the scenario's trim
                self.stick.release()
            self.state, self.state_wall = st, time.monotonic()
            self.load_time.update(st.t_ns * 1e-9, st.load_g)
            self.stray.update(st.t_ns * 1e-9, st, self.command)
            if st.phase == "ended" and self.outcome is None:
                self.outcome = "ended"
            mine = self.holder == self.pilot_id and not self.observer
            self.version += 1
        if mine and st.phase != "ended":
            if not self.stick.engaged:
                self.stick.engage(st)  # bumpless: start from what the sim flies
            self._send_control()

    def _on_sim_event(self, ev):
        with self.lock:
            self.events.append(ev)
            if ev.event == "authority":
                self._set_holder(ev.detail or None)
            elif ev.event in M.TERMINAL_EVENTS:
                self.outcome = ev.event
            elif ev.event == "reset":
                self.outcome = None
            elif ev.event == "command_rejected" and f"{self.pilot_id!r}" in ev.detail:
                self.note = f"sim refused: {ev.detail}"
            self.version += 1

    def _on_sim_status(self, st):
        with self.lock:
            self.status = st
            self._set_holder(st.pilot_id)
            self.version += 1

    def _on_guidance_footprint(self, fp):
        with self.lock:
            self.footprint = fp
            self.version += 1

    def _on_guidance_command(self, cmd):
        with self.lock:
            self.command, self.command_wall = cmd, time.monotonic()
            self.version += 1

    def _set_holder(self, holder):
        # under self.lock
        if holder != self.pilot_id and self.holder == self.pilot_id:
            self.stick.release()  # next time control comes, re-engage bumplessly
        if holder == self.pilot_id and self.holder != self.pilot_id:
            self.note = ""
        self.holder = holder

    # -- sending ---------------------------------------------------------------
    @property
    def holds(self) -> bool:
        return self.holder == self.pilot_id and not self.observer

    def _send_control(self):
        a, b, j = self.stick.command()
        if a is None:
            return
        # zenoh's thread (per state) and the app's (per key) both send: one at a time, so
        # the sim never sees seq n+1 before n (it would refuse n as stale)
        with self._send_lock:
            self.seq += 1
            self._pub.put(
                M.encode(
                    M.make(
                        M.PilotControl,
                        pilot_id=self.pilot_id,
                        seq=self.seq,
                        step=-1,
                        alpha_deg=a,
                        bank_deg=b,
                        jettison=j,
                        source="console",
                    )
                )
            )
            self.sent += 1

    def control_changed(self):
        """After a key: send now rather than at the next state (a paused sim still publishes
        states, so control keeps flowing either way)."""
        if self.holds and self.stick.engaged:
            self._send_control()

    def tell(self, note: str) -> None:
        with self.lock:
            self.note = note
            self.version += 1

    def send_command(self, action: str, target: str = "") -> bool:
        if self.observer:
            self.tell("observer: sends nothing")
            return False
        self._cmd_pub.put(
            M.encode(M.make(M.SimCommand, action=action, pilot_id=self.pilot_id, target=target))
        )
        return True

    def toggle_autopilot(self) -> str:
        """Hand control to the standby autopilot, or take it back from it."""
        if self.holds:
            self.send_command("handover", self.autopilot_id)
            return f"autopilot on: control to {self.autopilot_id}"
        if self.holder == self.autopilot_id:
            self.send_command("handover", self.pilot_id)
            return "autopilot off: taking control"
        return f"no control to hand over (held by {self.holder or 'nobody'})"

    def take_control(self) -> str:
        if self.holds:
            return "you have control"
        self.send_command("handover", self.pilot_id)
        return "asked for control (granted if it is free)"

    def hand_over(self) -> str:
        """Give control to the next other pilot console in the sim's list."""
        if not self.holds:
            return "you do not hold control"
        with self.lock:
            pilots = list(self.status.pilots) if self.status is not None else []
        others = [p for p in pilots if p not in (self.pilot_id, self.autopilot_id)]
        if not others:
            return "no other pilot console to hand over to"
        self.send_command("handover", others[0])
        return f"handing control to {others[0]}"

    def snapshot(self) -> dict:
        now = time.monotonic()
        with self.lock:
            return {
                "state": self.state,
                "status": self.status,
                "footprint": self.footprint,
                "command": self.command,
                "holder": self.holder,
                "outcome": self.outcome,
                "note": self.note,
                "limits": self.limits,
                "info": self.info,
                "sim_gone": self.sim_alive is False,
                "load_time": self.load_time,
                "stray": self.stray,
                "version": self.version,
                "state_age_s": None if self.state_wall is None else now - self.state_wall,
                "command_age_s": None if self.command_wall is None else now - self.command_wall,
                "events": list(self.events)[-5:],
            }

    def close(self):
        if self._closed:
            return
        self._closed = True
        # the scenario's fetch stops within a query's second (no sim yet): ended before
        # the session closes, it is never inside zenoh when the interpreter exits
        self._fetcher.join(timeout=2.0)
        self.node.close()


def add_attach_args(ap) -> None:
    """--session, --connect, --router and --zenoh-config of a console or a station
    attaching to a running session."""
    ap.add_argument("--session", required=True, help="the session to attach to (its id)")
    ap.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="connect here instead of the session file's endpoints (repeatable)",
    )
    bus.add_router_arg(ap)
    bus.add_zenoh_config_arg(ap)


def attach_endpoints(args) -> list[str]:
    """Where a console or a station attaching with `add_attach_args` connects: --connect
    and the router; none means the session file's endpoints."""
    return list(args.connect) + ([args.router] if args.router else [])
