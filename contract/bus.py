"""Zenoh configuration for a session: peer mode on loopback by default.

The embedded default needs no router: every node is a zenoh peer with
multicast scouting off, listening on a loopback port; the launcher gives each
node its own port and has it connect to all the others, a full mesh (zenoh
peers do not forward for each other: a message from the pilot reaches the
recorder only over a link between those two). `--listen` / `--connect` take any zenoh endpoint, so nodes on other
hosts, a router or an outside tool join the same way.

With `--router EP` (or $REENTRY_ZENOH_ROUTER) a node is a zenoh *client* of the
router at EP instead: it listens on nothing, and the router forwards between its
clients (`reentry router`, a session opened in mode "router"). A client waits for
its router (a line on stderr says so) up to ROUTER_WAIT_S, and reconnects on its
own when a cut link returns.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import random
import socket
import sys
import time

import zenoh

from contract import messages as M

DEFAULT_LEASE_MS = 10_000
# a node that sees the sim's liveliness token go waits this long for it to come back
# before it ends: a node frozen past its lease and thawed sees every peer "go" while its
# links are rebuilt, and must fly on, not quit
SIM_GONE_GRACE_S = 3.0


_HANDED_OUT: set[int] = set()
_LISTEN_PORTS = (10_000, 65_535)


def ephemeral_range() -> tuple[int, int]:
    """The kernel's range for outgoing connections' local ports."""
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range") as f:
            lo, hi = map(int, f.read().split())
        return lo, hi
    except (OSError, ValueError):
        return 32_768, 60_999  # Linux's default


@functools.cache
def _listen_candidates() -> list[int]:
    lo, hi = ephemeral_range()
    return [p for p in range(*_LISTEN_PORTS) if not lo <= p <= hi]


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """A loopback endpoint on a port that is free now, for a node to listen on later.

    Not port 0's choice: that comes from the ephemeral range, which the kernel also
    gives to outgoing connections, and between this check and the node's bind any
    zenoh link being opened could take it. A random port outside that range is only
    ever taken by a listener; a port this process handed out once is not given again."""
    ports = _listen_candidates()
    rng = random.SystemRandom()
    for _ in range(200):
        port = rng.choice(ports)
        if port in _HANDED_OUT:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind((host, port))
            except OSError:
                continue
        _HANDED_OUT.add(port)
        return f"tcp/{host}:{port}"
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:  # all taken: the OS's
        s.bind((host, 0))
        return f"tcp/{host}:{s.getsockname()[1]}"


ZENOH_CONFIG_ENV = "REENTRY_ZENOH_CONFIG"


ROUTER_ENV = "REENTRY_ZENOH_ROUTER"
ROUTER_WAIT_S = 60.0  # a client waits this long for its router to answer
_CLIENT_ATTEMPT_MS = 1000  # one connection attempt (Python handles signals between them)
DEFAULT_ROUTER_PORT = 7447  # zenoh's own


class BusConfigError(ValueError):
    """A zenoh configuration file that cannot be used, or a router that does not
    answer; str() says which and why (the command line prints it as one line)."""

    user_error = True


def _base(zenoh_config: str | None) -> tuple[zenoh.Config, bool]:
    """(config, secure): the node's zenoh config file (`--zenoh-config`, else
    $REENTRY_ZENOH_CONFIG, else none) and whether it sets up TLS links."""
    path = zenoh_config or os.environ.get(ZENOH_CONFIG_ENV) or None
    if path is None:
        return zenoh.Config(), False
    if not os.path.isfile(path):
        raise BusConfigError(f"zenoh config {path}: no such file")
    try:
        c = zenoh.Config.from_file(path)
    except Exception as e:  # noqa: BLE001 - zenoh raises its own error types
        raise BusConfigError(f"zenoh config {path}: {e}") from None
    try:
        secure = c.get_json("transport/link/tls/root_ca_certificate") is not None
    except Exception:  # noqa: BLE001
        secure = False
    return c, secure


def router_endpoint() -> str | None:
    """The router this process's nodes are clients of (`--router`), or None: peers."""
    return os.environ.get(ROUTER_ENV) or None


def config(
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    lease_ms: int | None = None,
    extra_json5: dict | None = None,
    zenoh_config: str | None = None,
    mode: str | None = None,
) -> zenoh.Config:
    """A session's config on top of the node's zenoh config file if it has one (TLS,
    authentication, ACL: see reentry.security): the given endpoints, no multicast
    scouting, fast reconnect. mode: "peer" (the default), "client" (the default when
    `router_endpoint()` names a router: connected to it first, listening on nothing)
    or "router". With TLS set up, the default listener is tls/ too."""
    c, secure = _base(zenoh_config)
    scheme = "tls" if secure else "tcp"
    router = router_endpoint()
    mode = mode or ("client" if router else "peer")
    connect = list(connect or [])
    if mode == "client":
        # a client listens on nothing: its router forwards for it
        listen = []
        if router and router not in connect:
            connect.insert(0, router)
        c.insert_json5("connect/timeout_ms", str(_CLIENT_ATTEMPT_MS))
    elif listen is None or not list(listen):
        # every peer listens (an ephemeral loopback port unless told otherwise): peers do
        # not route for each other, so the gossiped mesh needs a listener on each of them;
        # a router's default is zenoh's port on every interface
        listen = [
            f"{scheme}/0.0.0.0:{DEFAULT_ROUTER_PORT}"
            if mode == "router"
            else f"{scheme}/127.0.0.1:0"
        ]
    c.insert_json5("mode", json.dumps(mode))
    if mode == "router":
        # its own admin space says where it listens (reentry router prints it)
        c.insert_json5("adminspace", json.dumps({"enabled": True, "permissions": {"read": True}}))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(list(listen)))
    c.insert_json5("connect/endpoints", json.dumps(connect))
    # connect to a listener that starts later, retrying every 100 ms (stack-notes)
    c.insert_json5(
        "connect/retry",
        json.dumps({"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}),
    )
    if lease_ms is not None:
        c.insert_json5("transport/link/tx/lease", str(int(lease_ms)))
        c.insert_json5("transport/link/tx/keep_alive", "4")
    for k, v in (extra_json5 or {}).items():
        c.insert_json5(k, json.dumps(v))
    return c


def open_session(
    listen=None,
    connect=None,
    lease_ms=None,
    zenoh_config: str | None = None,
    mode: str | None = None,
    stop=None,
) -> zenoh.Session:
    """The session of `config(...)`. A client waits for its router: an attempt a second
    (signals are handled between them) until it answers, stop() is true (KeyboardInterrupt)
    or ROUTER_WAIT_S pass (BusConfigError)."""
    c = config(listen, connect, lease_ms, zenoh_config=zenoh_config, mode=mode)
    if json.loads(c.get_json("mode")) != "client":
        return zenoh.open(c)
    where = ", ".join(json.loads(c.get_json("connect/endpoints")))
    deadline = time.monotonic() + ROUTER_WAIT_S
    said = False
    while True:
        try:
            return zenoh.open(c)
        except zenoh.ZError:
            if stop is not None and stop():
                raise KeyboardInterrupt from None
            if time.monotonic() > deadline:
                raise BusConfigError(
                    f"no zenoh router answered at {where} within {ROUTER_WAIT_S:g} s"
                ) from None
            if not said:
                print(f"waiting for the zenoh router at {where} ...", file=sys.stderr, flush=True)
                said = True
            time.sleep(0.2)  # a refused connection fails at once: no busy loop


class SimWatch:
    """Whether the session's sim is gone: its liveliness token went and did not come
    back within grace_s (SIM_GONE_GRACE_S; `--sim-gone-grace-s`, longer than a link
    cut the node must sit out). A node frozen past its lease and thawed sees every peer
    "go" while its links are rebuilt, and must fly on, not end; a sim killed, or at the
    end of the session, is gone for good. (The recorder does not wait: it closes its file
    as soon as the sim goes.)"""

    def __init__(self, z: zenoh.Session, session: str, grace_s: float = SIM_GONE_GRACE_S):
        self.grace_s = grace_s
        self._seen = False
        self._gone_at: float | None = None
        self._sub = z.liveliness().declare_subscriber(
            f"{M.PREFIX}/{session}/alive/sim/*", self._on, history=True
        )

    def _on(self, sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self._seen = True
            self._gone_at = None
        elif self._seen:
            self._gone_at = time.monotonic()

    def gone(self) -> bool:
        t = self._gone_at
        return t is not None and time.monotonic() - t > self.grace_s


def scenario_info(
    z: zenoh.Session,
    session: str,
    timeout_s: float = 30.0,
    accept=None,
    on_refused=None,
    stop=None,
    with_payload: bool = False,
):
    """The sim's `sim/scenario`, asked of its queryable until a valid answer comes, or
    None after timeout_s (or once stop() is true). accept(info) → the value returned
    (raise ValueError to refuse an answer); on_refused(reason, detail) hears each refused
    answer; with_payload: (value, the answer's bytes), for a log that keeps them."""
    key = M.TOPICS["sim/scenario"].key(session)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not (stop is not None and stop()):
        try:
            replies = list(z.get(key, timeout=min(1.0, max(0.1, deadline - time.monotonic()))))
        except zenoh.ZError as e:
            if on_refused is not None:
                on_refused("query_failed", str(e))
            replies = []
        for reply in replies:
            if reply.ok is None:
                continue
            # any peer may answer: take the first answer that is a valid scenario
            payload = reply.ok.payload.to_bytes()
            try:
                info = M.decode("sim/scenario", payload)
                value = accept(info) if accept is not None else info
            except ValueError as e:  # MessageError, ScenarioError
                if on_refused is not None:
                    on_refused(getattr(e, "reason", "bad_scenario"), str(e))
                continue
            return (value, payload) if with_payload else value
        time.sleep(0.1)
    return None


def use_zenoh_config(path: str) -> str:
    """--zenoh-config: the file is this process's bus configuration, for every session it
    opens (set through the environment, so the nodes need not pass it down)."""
    os.environ[ZENOH_CONFIG_ENV] = path
    return path


def use_router(endpoint: str) -> str:
    """--router: every session this process opens (and the nodes it starts, through the
    environment) is a client of this router."""
    os.environ[ROUTER_ENV] = endpoint
    return endpoint


def add_router_arg(ap) -> None:
    ap.add_argument(
        "--router",
        metavar="ENDPOINT",
        default=None,
        type=use_router,
        help="join as a zenoh client of the router at ENDPOINT (see `reentry router`) "
        f"instead of a peer of the mesh (default ${ROUTER_ENV})",
    )


def add_zenoh_config_arg(ap) -> None:
    ap.add_argument(
        "--zenoh-config",
        metavar="FILE",
        default=None,
        type=use_zenoh_config,
        help="a zenoh config file under ours: TLS, authentication, access control "
        f"(see `reentry secure-setup`; default ${ZENOH_CONFIG_ENV})",
    )


def _grace_s(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not 0.0 <= v <= 3600.0:
        raise argparse.ArgumentTypeError(f"{text!r}: seconds, from 0 to 3600")
    return v


def add_bus_args(ap) -> None:
    """--listen / --connect / --router / --session ... for every command that joins a
    session."""
    ap.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)",
    )
    ap.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="zenoh endpoint to connect to (repeatable)",
    )
    add_router_arg(ap)
    ap.add_argument("--session", default="default", help="session id (topics reentry/<id>/...)")
    ap.add_argument(
        "--lease-ms",
        type=int,
        help="zenoh link lease: how soon others see this node gone if it freezes "
        f"(default {DEFAULT_LEASE_MS} ms)",
    )
    add_zenoh_config_arg(ap)
    ap.add_argument(
        "--sim-gone-grace-s",
        type=_grace_s,
        default=SIM_GONE_GRACE_S,
        metavar="S",
        help="the sim's token gone this long ends the node (default %(default)g s): make it "
        "longer than a network cut the node must fly through",
    )
