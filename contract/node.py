"""The node skeleton: what every process on the bus does the same way.

    with Node(NodeConfig.from_args("guidance", args)) as node:
        pub = node.publisher("guidance/command", express=True)
        node.subscribe("sim/state", on_state)          # decoded; bad input counted
        info = node.scenario()                         # the sim's sim/scenario
        node.announce()                                # liveliness: "I am here"
        while not node.stop.is_set() and not node.sim_gone():
            ...

`Node` owns the zenoh session, the liveliness token (`alive/<role>/<id>`), the
`node/status` publisher of the node's `InputHealth`, the watch on the sim's
token, the fetch of `sim/scenario`, and the shutdown: SIGINT and SIGTERM set
`node.stop`, and leaving the `with` block publishes the last status, takes the
token back and closes the session. The token is declared by `announce()`,
after the node's subscriptions, so that whoever sees it can count on them.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import threading
import uuid
from collections.abc import Callable

import zenoh

from contract import bus
from contract import messages as M
from contract.health import InputHealth, StatusPublisher


@dataclasses.dataclass(frozen=True, kw_only=True)
class NodeConfig:
    role: str  # the token's role: sim, guidance, pilot, observer, ...
    node_id: str  # unique in the session
    session: str = "default"
    listen: tuple[str, ...] = ()  # zenoh endpoints; none: an ephemeral loopback port
    connect: tuple[str, ...] = ()
    lease_ms: int | None = None
    status: bool = True  # publish node/status (the sim has sim/status instead)
    watch_sim: bool = True  # follow the sim's token (the sim does not)
    signals: bool = True  # SIGINT / SIGTERM set node.stop (main thread only)
    # zenoh mode: None is a peer, or a client of `--router` when one is named; "router"
    mode: str | None = None
    sim_gone_grace_s: float = bus.SIM_GONE_GRACE_S  # see bus.SimWatch

    @classmethod
    def from_args(cls, role: str, args, node_id: str | None = None, **kw) -> "NodeConfig":
        """From the options of `bus.add_bus_args`."""
        return cls(
            role=role,
            node_id=node_id or uuid.uuid4().hex[:8],
            session=args.session,
            listen=tuple(args.listen or ()),
            connect=tuple(args.connect or ()),
            lease_ms=args.lease_ms,
            sim_gone_grace_s=getattr(args, "sim_gone_grace_s", bus.SIM_GONE_GRACE_S),
            **kw,
        )


class Node:
    def __init__(self, config: NodeConfig, log: Callable[[str], None] | None = None):
        """log: where refused input is noted (stderr by default)."""
        self.config = config
        self.session = config.session
        self.node_id = config.node_id
        self.stop = threading.Event()
        self.z: zenoh.Session | None = None
        self.health = InputHealth(config.role, config.node_id, log=log)
        self._status: StatusPublisher | None = None
        self._sim: bus.SimWatch | None = None
        self._token = None
        self._declared: list = []
        self._previous_handlers: dict[int, object] = {}

    # -- lifecycle -------------------------------------------------------------------
    def open(self) -> "Node":
        c = self.config
        if c.signals and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous_handlers[sig] = signal.signal(sig, self._signalled)
        self.z = bus.open_session(
            list(c.listen) or None, list(c.connect), c.lease_ms, mode=c.mode, stop=self.stop.is_set
        )
        if c.status:
            self._status = StatusPublisher(self.z, c.session, self.health)
        if c.watch_sim:
            self._sim = bus.SimWatch(self.z, c.session, c.sim_gone_grace_s)
        return self

    def __enter__(self) -> "Node":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def _signalled(self, signum, frame) -> None:
        self.stop.set()

    def announce(self) -> None:
        """Declare the liveliness token: call it once the subscriptions are in place."""
        if self._token is None:
            self._token = self.z.liveliness().declare_token(
                M.alive_key(self.session, self.config.role, self.node_id)
            )

    def close(self) -> None:
        """The last status, the token back, the session closed, the signals restored."""
        if self.z is None:
            return
        try:
            if self._status is not None:
                self._status.close()
            for obj in [self._token, *self._declared]:
                if obj is None:
                    continue
                try:
                    obj.undeclare()
                except Exception:  # noqa: BLE001 - closing anyway
                    pass
        finally:
            self.z.close()
            self.z = None
            for sig, h in self._previous_handlers.items():
                signal.signal(sig, h)
            self._previous_handlers.clear()

    # -- the bus ---------------------------------------------------------------------
    def key(self, topic: str) -> str:
        return M.TOPICS[topic].key(self.session)

    def publisher(self, topic: str, *, express: bool = False):
        """A publisher of `topic` that blocks rather than drop (our messages are small and
        every one counts: a lost control in lockstep stalls the session)."""
        return self.z.declare_publisher(
            self.key(topic), express=express, congestion_control=zenoh.CongestionControl.BLOCK
        )

    def subscribe(self, topic: str, on_message: Callable, *, decode: bool = True):
        """on_message(msg) for each valid message of `topic` (a payload that is not one is
        counted in node/status and dropped); decode=False: on_message(sample)."""
        if decode:

            def cb(sample):
                msg = self.health.decode(topic, sample.payload.to_bytes())
                if msg is not None:
                    on_message(msg)
        else:
            cb = on_message
        sub = self.z.declare_subscriber(self.key(topic), cb)
        self._declared.append(sub)
        return sub

    def scenario(self, timeout_s: float = 30.0, accept=None):
        """The sim's sim/scenario (or accept(info), see `bus.scenario_info`); refused
        answers are counted. TimeoutError when no sim answers within timeout_s."""
        got = bus.scenario_info(
            self.z,
            self.session,
            timeout_s,
            accept=accept,
            on_refused=lambda r, d: self.health.refuse("sim/scenario", r, d),
        )
        if got is None:
            raise TimeoutError(f"no sim answered {self.key('sim/scenario')} within {timeout_s:g} s")
        return got

    def sim_gone(self) -> bool:
        """The session's sim went and did not come back (`bus.SimWatch`)."""
        return self._sim is not None and self._sim.gone()


def _guidance_rate(text: str) -> float:
    try:
        hz = float(text)
    except ValueError:
        hz = float("nan")
    if not 0.0 < hz <= M.MAX_GUIDANCE_RATE_HZ:
        raise argparse.ArgumentTypeError(
            f"{text!r}: a rate in Hz, above 0 and at most {M.MAX_GUIDANCE_RATE_HZ:g}"
        )
    return hz


def add_guidance_rate_args(ap) -> None:
    """--command-rate-hz and --footprint-rate-hz: guidance's rates on a real-time (or
    scaled) clock, for the guidance node and for the launchers that start one. A
    lockstep guidance answers fixed steps instead (its --every-steps)."""
    ap.add_argument(
        "--command-rate-hz",
        type=_guidance_rate,
        default=M.REALTIME_COMMAND_RATE_HZ,
        help="real time: guidance/command this often (default %(default)g Hz)",
    )
    ap.add_argument(
        "--footprint-rate-hz",
        type=_guidance_rate,
        default=M.REALTIME_FOOTPRINT_RATE_HZ,
        help="real time: guidance/footprint this often (default %(default)g Hz)",
    )
