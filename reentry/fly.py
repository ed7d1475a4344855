"""`reentry fly SCENARIO`: a person flies the entry from the console.

Starts the sim, the recorder, the guidance node and a standby autopilot as
processes on one full-mesh loopback zenoh network (the helpers of
reentry.launch), then runs the console in this process, in the foreground.
The console holds control (pilot id `pilot-1`); `a` hands it to the standby
autopilot and back; if the console goes away the sim gives control to the
autopilot (`--on-pilot-lost autopilot`, or `hold`: the last command holds).
Quitting (q) stops every node (the sim first, so the log has its last state),
leaves the MCAP (and .rrd) behind and prints the summary. The nodes' output
goes to OUT/<session>.log: the terminal belongs to the console.

With `--web` the browser station (pilot_console/station.py) replaces the console: the
terminal prints the station's URL and the nodes' output (also in the log), the sim
waits for the first tab, which flies as `pilot-1`, and Ctrl-C stops every node.
`--secure DIR` gives each node, and the console or the station, its role's
credentials of `reentry secure-setup DIR` (TLS links, passwords, the ACL).
"""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import uuid

from contract import bus, sessions
from contract.node import add_guidance_rate_args
from flightlog.report import default_out as report_out
from pilot_console import station
from pilot_console.app import ConsoleApp
from pilot_console.joystick import open_joystick
from pilot_console.link import ConsoleLink
from reentry.launch import (
    Mesh,
    add_foxglove_arg,
    cpu_plan,
    ensure_kernels,
    last_json_line,
    node_command,
    secure_configs,
    spawn,
    stop,
)
from reentry.summary import print_summary
from simnode.scenario import ScenarioError, load
from simnode.sim.clock import parse_clock

PILOT_ID, AUTOPILOT_ID = "pilot-1", "autopilot"
NOT_JOINED_EXIT = 3  # the sim's exit code when a node it waits for never joined


class NodeOutput:
    """Where the nodes' output goes: the log file, and with `--web` the terminal too
    (each line named for its node, copied by one thread per node)."""

    def __init__(self, log, to_terminal: bool):
        self.log = log
        self.to_terminal = to_terminal
        self._lock = threading.Lock()
        self._threads: list[threading.Thread] = []

    def target(self):
        return subprocess.PIPE if self.to_terminal else self.log

    def follow(self, name: str, p: subprocess.Popen, stream) -> None:
        if stream is None:
            return
        t = threading.Thread(target=self._copy, args=(name, stream), daemon=True)
        t.start()
        self._threads.append(t)

    def _copy(self, name, stream):
        for line in iter(stream.readline, b""):
            with self._lock:
                self.log.write(line)
                self.log.flush()
                text = line.decode(errors="replace")
                if not text.startswith(name + ":"):  # the sim names itself already
                    text = f"{name}: {text}"
                try:
                    sys.stdout.write(text)
                    sys.stdout.flush()
                except (OSError, ValueError):
                    pass
        stream.close()

    def join(self) -> None:
        for t in self._threads:
            t.join(timeout=5.0)


def _start_nodes(args, session, mesh, procs, sim_out, out: NodeOutput, mcap, rrd, zc) -> None:
    """The sim (on its own core), the recorder, guidance and the standby autopilot, each
    out of the terminal's signals (the launcher stops them in order). zc: a role's zenoh
    config (None without --secure)."""
    sim_cpus, other_cpus = cpu_plan(not args.no_pin)
    sim_cmd = node_command(
        "sim",
        session,
        mesh.net("sim"),
        args.scenario,
        clock=args.clock,
        authority=PILOT_ID,
        autopilot_id=AUTOPILOT_ID,
        on_pilot_lost=args.on_pilot_lost,
        wait_for=f"recorder,guidance,pilot/{PILOT_ID},pilot/{AUTOPILOT_ID}"
        + (",foxglove" if args.foxglove is not None else ""),
        # with --web the flight starts when the pilot's tab opens, however late
        wait_timeout_s="inf" if args.web else 60,
        json=True,
        rate_hz=args.rate_hz,
    )
    both = subprocess.STDOUT if args.web else out.log
    procs["sim"] = spawn(
        sim_cmd, sim_out, sim_cpus, stderr=out.target(), own_session=True, zenoh_config=zc("sim")
    )
    rec = node_command(
        "recorder", session, mesh.net("recorder"), mcap=mcap, rrd=rrd, viewer=args.viewer
    )
    guidance = node_command(
        "guidance",
        session,
        mesh.net("guidance"),
        mode=args.guidance_mode,
        command_rate_hz=args.command_rate_hz,
        footprint_rate_hz=args.footprint_rate_hz,
    )
    autopilot = node_command(
        "pilot",
        session,
        mesh.net("autopilot"),
        pilot="autopilot",
        standby=True,
        pilot_id=AUTOPILOT_ID,
    )
    nodes = [("recorder", rec, "recorder"), ("guidance", guidance, "guidance")]
    nodes.append(("autopilot", autopilot, "pilot"))
    if args.foxglove is not None:
        # the live server watches with an observer's credentials
        live = node_command("foxglove", session, mesh.net("foxglove"), port=args.foxglove)
        nodes.append(("foxglove", live, "observer"))
    for name, cmd, role in nodes:
        procs[name] = spawn(
            cmd, out.target(), other_cpus, stderr=both, own_session=True, zenoh_config=zc(role)
        )
    for name, p in procs.items():
        out.follow(name, p, p.stderr if name == "sim" else p.stdout)


def _checked(args) -> str | None:
    """The session id, or None when the arguments are refused (said why)."""
    try:
        load(args.scenario).with_rate(args.rate_hz)
        if parse_clock(args.clock)[0] == "lockstep":
            raise ValueError(
                "--clock lockstep waits for a reply to every step: a person "
                "flies in realtime or scaled:N"
            )
        session = args.session or f"fly-{uuid.uuid4().hex[:8]}"
        sessions.path_of(session)
    except (ScenarioError, ValueError) as e:
        print(f"reentry fly: {e}", file=sys.stderr)
        return None
    why = None
    if args.web and args.foxglove is not None and args.foxglove == args.port != 0:
        why = (
            f"--port {args.port} and --foxglove {args.foxglove}: the station and "
            "Foxglove's server need a port each"
        )
    elif args.web:
        why = station.cannot_listen(args.bind, args.port)
    if why is not None:
        print(f"reentry fly: {why}", file=sys.stderr)
        return None
    if not args.web and not sys.stdout.isatty():
        print(
            "reentry fly: needs a terminal (stdout is not a tty); --web flies from a browser",
            file=sys.stderr,
        )
        return None
    return session


def fly(args) -> int:
    session = _checked(args)
    if session is None:
        return 2
    roles = ["sim", "recorder", "guidance", "autopilot", "console"]
    node_roles = {"sim": "sim", "recorder": "recorder", "guidance": "guidance"}
    node_roles.update(autopilot="pilot", console="console")
    if args.foxglove is not None:
        roles.append("foxglove")
        node_roles["foxglove"] = "observer"
    secure = {}
    if args.secure:
        secure = secure_configs(args.secure, sorted(set(node_roles.values())), "reentry fly")
        if secure is None:
            return 2
        # the console's (or the station's tabs') bus: this process's zenoh config
        os.environ[bus.ZENOH_CONFIG_ENV] = secure["console"]
    os.makedirs(args.out, exist_ok=True)
    mcap = args.mcap or os.path.join(args.out, f"{session}.mcap")
    rrd = None if args.no_rrd else (args.rrd or os.path.join(args.out, f"{session}.rrd"))
    log_path = os.path.join(args.out, f"{session}.log")
    if args.web:
        roles.remove("console")  # the tabs connect to every node; none listens for them
    mesh = Mesh(
        roles, extra_connect=args.connect, scheme="tls" if secure else "tcp", router=args.router
    )
    ensure_kernels()  # before the console takes the terminal
    log = open(log_path, "ab")
    out = NodeOutput(log, to_terminal=args.web)
    sim_out = tempfile.TemporaryFile()  # the sim's JSON summary
    procs: dict[str, subprocess.Popen] = {}
    holder: dict = {}
    web_rc = 0
    try:
        _start_nodes(args, session, mesh, procs, sim_out, out, mcap, rrd, lambda r: secure.get(r))
        sessions.write(
            session,
            mesh.session_endpoints(),
            launcher="fly",
            scenario=args.scenario,
            authority=PILOT_ID,
            autopilot_id=AUTOPILOT_ID,
            mcap=mcap,
            rrd=rrd,
        )
        if args.web:
            web_rc = _fly_from_browser(args, session, mesh, procs, log_path)
        else:
            _fly_from_terminal(args, session, mesh, mcap, holder)
    finally:
        _stop_nodes(procs, holder.get("link"))
        sessions.remove(session)
        out.join()
        log.close()
    sim_out.seek(0)
    summary = last_json_line(sim_out.read())
    sim_out.close()
    failed = {n: p.returncode for n, p in procs.items() if p.returncode not in (0, -2, 130)}
    if args.web and failed.get("sim") == NOT_JOINED_EXIT:
        # Ctrl-C while the sim waited for the pilot's page: stopped, not failed
        del failed["sim"]
        summary = None
        print("reentry fly: stopped before the pilot's page opened: nothing was flown")
    try:
        _report(summary, mcap, rrd, log_path, failed)
    except OSError:
        pass  # the terminal is gone (hang-up): the files are the report
    return web_rc or (1 if failed else 0)


def _fly_from_terminal(args, session, mesh, mcap, holder: dict) -> None:
    """The console in this terminal, until q (or a hang-up, or a kill). `holder["link"]`:
    its link, closed by the caller after the sim has stopped."""
    link = holder["link"] = ConsoleLink(
        session,
        PILOT_ID,
        connect=mesh.peers("console"),
        listen=mesh.endpoints["console"],
        autopilot_id=AUTOPILOT_ID,
    )
    # the terminal closed, or a kill: quit as with q, so the nodes stop in order
    app = ConsoleApp(
        link,
        title=f"log {mcap}",
        joystick=None if args.no_joystick else open_joystick(),
        exit_signals=(signal.SIGHUP, signal.SIGTERM),
    )
    app.run_until_signalled()


def _fly_from_browser(args, session, mesh, procs, log_path) -> int:
    """The browser station until Ctrl-C (or SIGTERM, SIGHUP): the first tab is pilot-1.
    Returns 0, or 2 when the station cannot listen (said why)."""
    config = station.StationConfig(
        session=session,
        connect=tuple(ep for r in mesh.roles for ep in mesh.endpoints[r]) + tuple(args.connect),
        autopilot_id=AUTOPILOT_ID,
        pilot_prefix="pilot",
        observer_prefix="observer",
        bind=args.bind,
        port=args.port,
        token=station.token_for(args.bind),
    )
    said = {}

    def ready(port):
        station.print_urls(config, port)
        print(
            f"the flight starts when the pilot's page opens; Ctrl-C stops every node "
            f"(node output also in {log_path})",
            flush=True,
        )

    def sim_over():
        if procs["sim"].poll() is not None and not said:
            said["sim"] = True
            print("the sim has ended: Ctrl-C stops the station and the nodes", flush=True)
        return False

    def sim_first():
        # the sim stops while the pilot's tab is still on the bus: the log ends on the
        # pilot's control, not on a hand-over to the autopilot
        _stop_nodes({"sim": procs["sim"]}, None)

    return station.run(config, on_ready=ready, extra_stop=sim_over, on_stop=sim_first)


def _stop_nodes(procs, link) -> None:
    """The sim first (the recorder logs its last state and final status), then the
    console's link (gone first, the sim would hand control to the autopilot), then the
    rest."""
    if procs.get("sim") and procs["sim"].poll() is None:
        procs["sim"].send_signal(signal.SIGINT)
    stop(procs, (("sim", 10.0),))
    if link is not None:
        link.close()
    for name in ("guidance", "autopilot", "recorder", "foxglove"):
        p = procs.get(name)
        if p is not None and p.poll() is None:
            p.send_signal(signal.SIGINT)
    stop(procs, (("recorder", 15.0), ("guidance", 5.0), ("autopilot", 5.0), ("foxglove", 5.0)))


def _report(summary, mcap, rrd, log_path, failed) -> None:
    if summary is not None:
        if summary.get("outcome") == "flying":
            print("(quit before the end of entry: the figures are those at that moment)")
        print_summary(summary)
    print(f"flight log          {mcap}" + (f"  (Rerun: {rrd})" if rrd else ""))
    print(f"node output         {log_path}")
    if os.path.isfile(mcap):
        print(f"debrief             {report_command(mcap)}")
    for n, rc in failed.items():
        print(f"reentry fly: node {n} exited with {rc} (see {log_path})", file=sys.stderr)


def report_command(mcap: str) -> str:
    """The command that writes the flight's report (`reentry report`), beside the log."""
    return f"reentry report {shlex.quote(mcap)} --out {shlex.quote(report_out(mcap))}"


def add_args(ap) -> None:
    ap.add_argument("scenario", help="scenario file or preset name")
    ap.add_argument("--clock", default="realtime", help="realtime | scaled:N")
    ap.add_argument("--rate-hz", type=float, help="control rate (default: the scenario's, 50)")
    ap.add_argument("--session", help="session id (default: a fresh fly-XXXXXXXX)")
    ap.add_argument("--out", default="out", help="folder for the MCAP, .rrd and node log")
    ap.add_argument("--mcap", help="flight log (default OUT/<session>.mcap)")
    ap.add_argument("--rrd", help="Rerun recording (default OUT/<session>.rrd)")
    ap.add_argument("--no-rrd", action="store_true", help="no Rerun recording")
    ap.add_argument(
        "--viewer",
        metavar="spawn|web|URL",
        help="also show the Rerun views live (see reentry record)",
    )
    ap.add_argument(
        "--on-pilot-lost",
        default="autopilot",
        choices=("autopilot", "hold"),
        help="when the console holding control goes away: the autopilot takes "
        "over, or the last command holds",
    )
    ap.add_argument(
        "--guidance-mode", default="wingrove", choices=("wingrove", "predictor-corrector")
    )
    add_guidance_rate_args(ap)
    ap.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="also connect every node to this endpoint (a router or another peer)",
    )
    bus.add_router_arg(ap)
    add_foxglove_arg(ap)
    ap.add_argument("--no-pin", action="store_true", help="do not pin the sim to one core")
    ap.add_argument("--no-joystick", action="store_true", help="ignore a joystick or gamepad")
    ap.add_argument(
        "--web",
        action="store_true",
        help="fly from a browser: the station's URL in place of the terminal console",
    )
    station.add_web_args(ap)
    ap.add_argument(
        "--secure",
        metavar="DIR",
        help="TLS links, passwords and the ACL of `reentry secure-setup DIR`: each "
        "node, and the console, gets its role's credentials",
    )
