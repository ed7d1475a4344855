"""`reentry run`: one session's nodes as separate processes on one zenoh network.

Each node listens on a free loopback port (peer mode, multicast scouting
off) and connects to all the others (`Mesh`). The sim waits for them
before t = 0, so nothing is lost at the start. The run ends with the entry
(or Ctrl-C); the exit code is non-zero if any node failed. The helpers here
(`spawn`, `cpu_plan`, `Mesh`, `stop`, `secure_configs`) are shared with `reentry fly`. While it
runs, the session's endpoints are in its session file (contract.sessions), so
`reentry console --session ID` can watch it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import uuid

from contract import bus, sessions
from contract import messages as M
from contract.node import add_guidance_rate_args
from flightlog.foxglove import DEFAULT_PORT as FOXGLOVE_PORT
from pilot_node.registry import from_spec, needs_guidance
from reentry.summary import print_summary
from simnode.profile import ProfileError
from simnode.scenario import ScenarioError, load
from simnode.sim.clock import parse_clock
from simnode.sources import kernels_cached

PY = sys.executable
SIM_STOP_GRACE_S = 15.0
ABORTED_EXIT = 4  # the session ended before the flight did (summary outcome "aborted")
PILOT_ID, AUTOPILOT_ID = "pilot-1", "autopilot"  # as `reentry fly` names them


NODE_MODULES = {
    "sim": "simnode.sim",
    "recorder": "flightlog.recorder",
    "guidance": "guidance_node.node",
    "pilot": "pilot_node.node",
    "foxglove": "flightlog.live",
}


def add_foxglove_arg(ap) -> None:
    ap.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=FOXGLOVE_PORT,
        default=None,
        metavar="PORT",
        help="also serve the session live to Foxglove on ws://127.0.0.1:PORT "
        "(default port %(const)s; see reentry foxglove)",
    )


def node_command(role: str, session: str, net: list[str], *positional: str, **options) -> list[str]:
    """The command line (after `python -m`) of one node of a launched session, for `run`,
    `fly` and `soak` alike. role: a key of NODE_MODULES; net: its `Mesh.net(...)`;
    options by name (rate_hz → --rate-hz VALUE; True → the bare flag; None or False:
    left out)."""
    cmd = [NODE_MODULES[role], *positional, "--session", session]
    for name, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + name.replace("_", "-")
        cmd += [flag] if value is True else [flag, str(value)]
    return cmd + list(net)


def lockstep_options(rate_hz: float) -> tuple[dict, dict]:
    """(guidance's, the pilot's) options in lockstep: guidance answers fixed steps, and a
    pilot flying its commands waits for each."""
    every = M.lockstep_every_steps(rate_hz)
    footprint = M.lockstep_every_steps(rate_hz, M.LOCKSTEP_FOOTPRINT_PERIOD_S)
    return (
        {"lockstep": True, "every_steps": every, "footprint_every_steps": footprint},
        {"every_steps": every},
    )


def spawn(
    args: list[str],
    stdout=None,
    cpus: set[int] | None = None,
    stderr=None,
    own_session: bool = False,
    zenoh_config: str | None = None,
) -> subprocess.Popen:
    """`python -m ARGS` as a child node (no stdin: a console may own the terminal).
    own_session: out of the terminal's signals (a hang-up reaches only the
    launcher, which then stops the nodes in order). zenoh_config: the node's own
    bus configuration (its credentials, with --secure)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    if zenoh_config:
        env[bus.ZENOH_CONFIG_ENV] = zenoh_config
    p = subprocess.Popen(
        [PY, "-m", *args],
        stdout=stdout,
        stderr=stderr,
        stdin=subprocess.DEVNULL,
        env=env,
        start_new_session=own_session,
    )
    if cpus:
        try:
            os.sched_setaffinity(p.pid, cpus)
        except OSError:
            pass
    return p


def cpu_plan(pin: bool) -> tuple[set[int] | None, set[int] | None]:
    """(sim's cpus, the other nodes' cpus). The lockstep loop is a ping-pong
    between processes: with the sim on a core of its own its caches stay warm
    (measured 1.4-1.7x the steps/s of letting the OS move them on 2 cores)."""
    if not pin or not hasattr(os, "sched_getaffinity"):
        return None, None
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        return None, None
    return {cpus[0]}, set(cpus[1:])


class Mesh:
    """A full mesh on loopback: each role listens on its own free port (or the
    given endpoints) and connects to every other role (peers do not forward).
    With a router, no mesh: every role is a client of the router (`--router`), and
    the session's only endpoint is the router's."""

    def __init__(
        self,
        roles: list[str],
        listen: dict[str, list[str]] | None = None,
        extra_connect=(),
        scheme: str = "tcp",
        router: str | None = None,
    ):
        self.roles = list(roles)
        self.router = router
        free = lambda: bus.free_tcp_endpoint().replace("tcp/", f"{scheme}/", 1)
        if router:
            self.endpoints = {r: [] for r in self.roles}
        else:
            self.endpoints = {r: list((listen or {}).get(r) or [free()]) for r in self.roles}
        self.extra_connect = list(extra_connect)

    def session_endpoints(self) -> dict[str, list[str]]:
        """What the session file lists for others to join: every node's endpoints (none
        for a router's clients) and the router's."""
        return {**self.endpoints, "router": [self.router]} if self.router else dict(self.endpoints)

    def peers(self, role: str) -> list[str]:
        if self.router:
            return [self.router] + self.extra_connect
        return [
            ep for r in self.roles if r != role for ep in self.endpoints[r]
        ] + self.extra_connect

    def net(self, role: str) -> list[str]:
        """--listen / --connect (or --router) arguments of a role."""
        if self.router:
            return ["--router", self.router] + [
                a for ep in self.extra_connect for a in ("--connect", ep)
            ]
        out = [a for ep in self.endpoints[role] for a in ("--listen", ep)]
        return out + [a for ep in self.peers(role) for a in ("--connect", ep)]


def stop(procs: dict[str, subprocess.Popen], graces: tuple[tuple[str, float], ...]) -> set[str]:
    """Wait for each named node its grace, then terminate (then kill) it.
    Returns the names that had to be stopped by us."""
    stopped_by_us: set[str] = set()
    for name, grace in graces:
        p = procs.get(name)
        if p is None:
            continue
        try:
            p.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            stopped_by_us.add(name)
            p.terminate()
            try:
                p.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    return stopped_by_us


def ensure_kernels() -> None:
    """Compile the physics kernels here, once, when these sources have none in the cache
    (a fresh clone without `make install`, or after a change): else every node that
    starts compiles them at the same time, about 20 s each on the same two cores, and
    the sim may give up waiting for the others. `reentry.warm` says what it does."""
    if not kernels_cached():
        subprocess.run([PY, "-m", "reentry.warm"], check=False)


def last_json_line(out: bytes | None) -> dict | None:
    for line in reversed((out or b"").decode(errors="replace").splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    return None


def _sim_output(procs) -> tuple[bytes, bool]:
    """The sim's output once it ends, and whether Ctrl-C came first (every node is then
    interrupted, and a sim that does not stop in SIM_STOP_GRACE_S is killed: it must not
    hold the launcher and its terminal)."""
    try:
        out, _ = procs["sim"].communicate()
        return out, False
    except KeyboardInterrupt:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        try:
            out, _ = procs["sim"].communicate(timeout=SIM_STOP_GRACE_S)
        except subprocess.TimeoutExpired:
            print(
                f"reentry run: the sim did not stop within {SIM_STOP_GRACE_S:g} s of "
                "the interrupt; killing it",
                file=sys.stderr,
            )
            procs["sim"].kill()
            out, _ = procs["sim"].communicate()
        return out, True


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def interrupt_on_terminate() -> None:
    """SIGTERM and SIGHUP stop a launcher as Ctrl-C does (its nodes stopped in order, the
    log closed), instead of killing it and leaving its nodes running: a supervisor, a
    batch system or a closed terminal sends those."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _interrupt)


def _start_guided(args, session, net, zc, cpus, procs, guided, standby) -> None:
    """Guidance (for a guided pilot or the standby autopilot), the pilot, and the standby
    autopilot, into procs; in lockstep guidance answers fixed steps and the pilots flying
    its commands wait for each."""
    g_opts = {"command_rate_hz": args.command_rate_hz, "footprint_rate_hz": args.footprint_rate_hz}
    p_opts = {}
    if parse_clock(args.clock)[0] == "lockstep":
        g_opts, p_opts = lockstep_options(args.rate_hz or load(args.scenario).rate_hz)
    if guided:
        g_cmd = node_command(
            "guidance", session, net("guidance"), mode=args.guidance_mode, **g_opts
        )
        procs["guidance"] = spawn(g_cmd, cpus=cpus, zenoh_config=zc("guidance"))
    pilot_cmd = node_command(
        "pilot",
        session,
        net("pilot"),
        pilot=args.pilot,
        pilot_id=PILOT_ID,
        **(p_opts if needs_guidance(args.pilot) else {}),
    )
    procs["pilot"] = spawn(pilot_cmd, cpus=cpus, zenoh_config=zc("pilot"))
    if standby:
        ap_cmd = node_command(
            "pilot",
            session,
            net("autopilot"),
            pilot="autopilot",
            pilot_id=AUTOPILOT_ID,
            standby=True,
            **p_opts,
        )
        procs["autopilot"] = spawn(ap_cmd, cpus=cpus, zenoh_config=zc("pilot"))


def run(args) -> int:
    try:
        load(args.scenario).with_rate(args.rate_hz)
        parse_clock(args.clock)
        from_spec(args.pilot)
        session = args.session or f"run-{uuid.uuid4().hex[:8]}"
        sessions.path_of(session)
    except (ScenarioError, ProfileError, ValueError) as e:
        print(f"reentry run: {e}", file=sys.stderr)
        return 2
    recording = bool(args.mcap or args.rrd)
    standby = args.standby_autopilot
    guided = needs_guidance(args.pilot) or standby
    roles = (
        ["sim"]
        + (["recorder"] if recording else [])
        + (["guidance"] if guided else [])
        + ["pilot"]
        + (["autopilot"] if standby else [])
        + (["foxglove"] if args.foxglove is not None else [])
    )
    # the live server watches with an observer's credentials
    creds = ["observer" if r == "foxglove" else r for r in roles]
    secure = secure_configs(args.secure, creds) if args.secure else {}
    if secure is None:
        return 2
    mesh = Mesh(
        roles,
        {"sim": list(args.listen)},
        args.connect,
        scheme="tls" if secure else "tcp",
        router=args.router,
    )
    net = mesh.net
    zc = secure.get  # a role's zenoh config, None without --secure
    # the pilots by id (a role of the mesh is not a node's role on the bus)
    node_roles = {"pilot": f"pilot/{PILOT_ID}", "autopilot": f"pilot/{AUTOPILOT_ID}"}
    wait_for = [node_roles.get(r, r) for r in roles if r != "sim"]
    wait_for += [r for r in args.wait_for if r not in roles]

    sim_cmd = node_command(
        "sim",
        session,
        net("sim"),
        args.scenario,
        clock=args.clock,
        authority=PILOT_ID,
        autopilot_id=AUTOPILOT_ID if standby else None,
        on_pilot_lost="autopilot" if standby else None,
        wait_for=",".join(wait_for),
        json=True,
        rate_hz=args.rate_hz,
    )
    sim_cpus, other_cpus = cpu_plan(not args.no_pin)
    ensure_kernels()
    interrupt_on_terminate()
    procs: dict[str, subprocess.Popen] = {
        "sim": spawn(sim_cmd, subprocess.PIPE, sim_cpus, zenoh_config=zc("sim"))
    }
    if recording:
        rec = node_command("recorder", session, net("recorder"), mcap=args.mcap, rrd=args.rrd)
        procs["recorder"] = spawn(rec, cpus=other_cpus, zenoh_config=zc("recorder"))
    if args.foxglove is not None:
        live = node_command("foxglove", session, net("foxglove"), port=args.foxglove)
        procs["foxglove"] = spawn(live, cpus=other_cpus, zenoh_config=zc("observer"))
    _start_guided(args, session, net, zc, other_cpus, procs, guided, standby)
    sessions.write(
        session,
        mesh.session_endpoints(),
        launcher="run",
        scenario=args.scenario,
        authority=PILOT_ID,
        **({"autopilot_id": AUTOPILOT_ID} if standby else {}),
    )
    try:
        out, interrupted = _sim_output(procs)
        # the recorder ends by itself on the end of entry; the pilot with the sim
        stopped_by_us = stop(
            procs,
            (
                ("recorder", 15.0),
                ("guidance", 5.0),
                ("pilot", 3.0),
                ("autopilot", 3.0),
                ("foxglove", 5.0),
            ),
        )
    finally:
        sessions.remove(session)
    failed = {
        n: p.returncode for n, p in procs.items() if p.returncode != 0 and n not in stopped_by_us
    }
    return _report(args, session, last_json_line(out), failed, interrupted)


def _report(args, session: str, summary: dict | None, failed: dict, interrupted: bool) -> int:
    """The summary (one JSON object with --json), a line per failed node; the exit code."""
    if summary is not None:
        summary["session"] = session
        summary["nodes_failed"] = failed
        if args.json:
            print(json.dumps(summary))
        else:
            print_summary(summary)
    aborted = summary is not None and summary.get("abort") is not None
    for n, rc in failed.items():
        if not (n == "sim" and aborted):  # the sim has said why, in one line
            print(f"reentry run: node {n} exited with {rc}", file=sys.stderr)
    if interrupted:
        return 130
    if aborted:
        return ABORTED_EXIT
    return 1 if failed or summary is None else 0


def secure_configs(directory: str, roles, prog: str = "reentry run") -> dict[str, str] | None:
    """{role: DIR/<role>.json5} of `reentry secure-setup DIR`, or None (said why)."""
    out = {}
    for r in roles:
        p = os.path.join(directory, f"{r}.json5")
        if not os.path.isfile(p):
            print(
                f"{prog}: --secure {directory}: no {r}.json5 "
                f"(make it with `reentry secure-setup {directory}`)",
                file=sys.stderr,
            )
            return None
        out[r] = os.path.abspath(p)
    return out


def add_args(ap) -> None:
    ap.add_argument("scenario", help="scenario file or preset name")
    ap.add_argument(
        "--pilot",
        default="hold",
        help="hold | profile:FILE | autopilot (flies the guidance node's command) | "
        "human-model[:key=value,...] (follows it like a person)",
    )
    ap.add_argument("--clock", default="realtime", help="realtime | scaled:N | lockstep")
    ap.add_argument("--rate-hz", type=float, help="control rate (default: the scenario's, 50)")
    ap.add_argument("--session", help="session id (default: a fresh one)")
    ap.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="the sim's zenoh endpoint (default: a free loopback port)",
    )
    ap.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="also connect to this endpoint (a router or another peer)",
    )
    ap.add_argument(
        "--standby-autopilot",
        action="store_true",
        help=f"also start a standby autopilot ({AUTOPILOT_ID!r}, with guidance): a "
        f"sim/command handover to it flies it, and control goes to it if {PILOT_ID} leaves",
    )
    bus.add_router_arg(ap)
    add_foxglove_arg(ap)
    ap.add_argument("--mcap", help="write the flight log here")
    ap.add_argument("--rrd", help="write the Rerun recording here")
    ap.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    ap.add_argument(
        "--guidance-mode",
        default="wingrove",
        choices=("wingrove", "predictor-corrector"),
        help="with a guided pilot: constant trims (1961) or the bank predictor-corrector",
    )
    add_guidance_rate_args(ap)
    ap.add_argument(
        "--wait-for",
        action="append",
        default=[],
        metavar="ROLE",
        help="also hold t = 0 until a node of this role joins (e.g. observer, fuzz)",
    )
    ap.add_argument(
        "--secure",
        metavar="DIR",
        help="TLS links, passwords and the ACL of `reentry secure-setup DIR`: each "
        "node gets its role's credentials",
    )
    ap.add_argument(
        "--no-pin",
        action="store_true",
        help="do not pin the sim to one core and the other nodes to the rest",
    )
