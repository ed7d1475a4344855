"""`reentry router`: a zenoh router on the Python package, that joins the hosts of a
session.

    reentry router [--listen EP ...] [--connect EP ...] [--zenoh-config FILE]
                   [--session ID] [--lease-ms MS]

A session opened in mode "router" (the package has no zenohd and loads no plugins):
nodes started with `--router EP` are its clients and it forwards between them; it
connects to other routers with `--connect`. It listens on zenoh's port on every
interface unless told otherwise (tls/ when its config sets up TLS), prints the
endpoints it listens on, holds the token `alive/router/<id>` and publishes its own
`node/status` in the session `--session`, and runs until SIGINT or SIGTERM.

Security: with `--zenoh-config DIR/router.json5` of `reentry secure-setup`, every
message arrives at the router on the link of the client that sent it, so the router
is where the ACL judges it, on that client's certificate (CN = its role); the nodes
behind it then trust what the router forwards. A message the ACL drops at the router
never reaches anyone: zenoh says so only in its trace log, which the router reads
(`AclDrops`) and counts in its node/status, `rejected_by_reason` as
"<topic> acl_denied:<role>", with a line on stderr at most every few seconds.
"""

from __future__ import annotations

import json
import os
import re
import sys
import threading
import uuid

import zenoh

from contract import bus
from contract import messages as M
from contract.health import InputHealth
from contract.node import Node, NodeConfig

ACL_TARGET = "zenoh::net::routing::interceptor::access_control"
# one line per message the access control judges (zenoh 1.10's wording), e.g.
# "... CertCommonName(observer)+... is unauthorized to Put (ingress) on <the key>"
_DENIED = re.compile(
    r" is unauthorized to (?P<action>[A-Za-z/ ]+?) \((?P<flow>ingress|egress)\) on (?P<key>\S+)"
)
_SUBJECT = re.compile(r"CertCommonName\((?P<cn>[^)]*)\)")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def acl_enabled(zenoh_config: str | None) -> bool:
    """Whether the config file (or $REENTRY_ZENOH_CONFIG) turns zenoh's access control on."""
    path = zenoh_config or os.environ.get(bus.ZENOH_CONFIG_ENV)
    if not path:
        return False
    try:
        c = zenoh.Config.from_file(path)
        return bool(json.loads(c.get_json("access_control/enabled")))
    except Exception:  # noqa: BLE001 - a broken file is said when the session opens
        return False


class AclDrops:
    """Counts the messages zenoh's access control drops in this process.

    Zenoh has no counter of them; at trace level its access-control target writes
    one line per judged message to this process's stdout (fd 1). So fd 1 becomes a
    pipe read here: a denial on a topic key is counted (`on_denied(role, key, what)`),
    the lines that are not the access control's own pass on to stderr, and Python's
    own stdout keeps the terminal. Start it before the zenoh session opens."""

    def __init__(self, on_denied):
        self.on_denied = on_denied
        self.denied = 0
        terminal = os.dup(1)
        read_end, write_end = os.pipe()
        os.dup2(write_end, 1)
        os.close(write_end)
        sys.stdout = os.fdopen(terminal, "w", buffering=1)
        self._pipe = os.fdopen(read_end, "r", errors="replace")
        wanted = os.environ.get("RUST_LOG", "error")
        os.environ["RUST_LOG"] = f"{wanted},{ACL_TARGET}=trace"
        zenoh.init_log_from_env_or("error")
        threading.Thread(target=self._read, name="acl-log", daemon=True).start()

    def _read(self) -> None:
        for raw in self._pipe:
            line = _ANSI.sub("", raw)
            if ACL_TARGET not in line:
                sys.stderr.write(raw)
                continue
            self.judge(line)

    def judge(self, line: str) -> bool:
        """Count one line of the access control's log if it is a dropped message."""
        got = denied(line)
        if got is None:
            return False
        self.denied += 1
        self.on_denied(*got)
        return True


def denied(line: str) -> tuple[str, str, str] | None:
    """(the sender's role, the key, "<action> <flow>") of a message zenoh's access control
    dropped, from one line of its log; None for any other line. The permissions it
    caches for a subscription's key (wildcards, or the session's prefix alone) are not
    messages."""
    m = _DENIED.search(_ANSI.sub("", line))
    if m is None:
        return None
    key = m["key"]
    parts = key.split("/")
    if "*" in key or len(parts) < 3 or parts[0] != M.PREFIX:
        return None
    who = _SUBJECT.search(line)
    return (who["cn"] if who else "unknown", key, f"{m['action']} {m['flow']}")


def _locators(z: zenoh.Session) -> list[str]:
    """The endpoints the router listens on, from its admin space."""
    try:
        for reply in z.get(f"@/{z.info.zid()}/router", timeout=2.0):
            if reply.ok is not None:
                return list(json.loads(reply.ok.payload.to_bytes()).get("locators", []))
    except (zenoh.ZError, ValueError):
        pass
    return []


def run_router(args, ready=None) -> int:
    health_holder: list[InputHealth] = []

    def on_denied(role: str, key: str, what: str) -> None:
        if not health_holder:
            return
        prefix = f"{M.PREFIX}/{args.session}/"
        topic = key[len(prefix) :] if key.startswith(prefix) else key
        health_holder[0].refuse(topic, f"acl_denied:{role}", f"{what}, from client {role}")

    drops = AclDrops(on_denied) if acl_enabled(args.zenoh_config) else None
    cfg = NodeConfig(
        role="router",
        node_id=args.router_id or f"router-{uuid.uuid4().hex[:6]}",
        session=args.session,
        listen=tuple(args.listen),
        connect=tuple(args.connect),
        lease_ms=args.lease_ms,
        mode="router",
        watch_sim=False,
    )
    with Node(cfg, log=lambda line: print(line, file=sys.stderr, flush=True)) as node:
        health_holder.append(node.health)
        node.announce()
        eps = _locators(node.z) or list(args.listen)
        print(
            f"reentry router {node.node_id}: listening on {' '.join(eps)}"
            + (" (access control on: drops counted)" if drops else ""),
            flush=True,
        )
        if ready is not None:
            ready(node)
        while not node.stop.wait(0.5):
            pass
    return 0


def main(args) -> int:
    try:
        return run_router(args)
    except bus.BusConfigError as e:
        print(f"reentry router: {e}", file=sys.stderr)
        return 2


def add_args(ap) -> None:
    ap.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"endpoint to listen on (repeatable; default tcp/0.0.0.0:{bus.DEFAULT_ROUTER_PORT}, "
        "tls/ with a TLS config)",
    )
    ap.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="another router to join (repeatable)",
    )
    ap.add_argument("--session", default="default", help="the session of its node/status")
    ap.add_argument("--router-id", help="its id in alive/router/<id> (default: a fresh one)")
    ap.add_argument(
        "--lease-ms", type=int, help=f"zenoh link lease (default {bus.DEFAULT_LEASE_MS} ms)"
    )
    ap.add_argument(
        "--zenoh-config",
        metavar="FILE",
        default=None,
        type=bus.use_zenoh_config,
        help="zenoh config under ours: TLS, authentication, the ACL it enforces "
        "(`reentry secure-setup` writes router.json5)",
    )
