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
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import uuid

from contract import bus, sessions
from contract.node import add_guidance_rate_args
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
    spawn,
    stop,
)
from reentry.summary import print_summary
from simnode.scenario import ScenarioError, load
from simnode.sim.clock import parse_clock

PILOT_ID, AUTOPILOT_ID = "pilot-1", "autopilot"


def _start_nodes(args, session, mesh, procs, sim_out, log, mcap, rrd) -> None:
    """The sim (on its own core), the recorder, guidance and the standby autopilot, each
    out of the terminal's signals (the launcher stops them in order)."""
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
        wait_timeout_s=60,
        json=True,
        rate_hz=args.rate_hz,
    )
    procs["sim"] = spawn(sim_cmd, sim_out, sim_cpus, stderr=log, own_session=True)
    rec = node_command(
        "recorder", session, mesh.net("recorder"), mcap=mcap, rrd=rrd, viewer=args.viewer
    )
    procs["recorder"] = spawn(rec, log, other_cpus, stderr=log, own_session=True)
    procs["guidance"] = spawn(
        node_command(
            "guidance",
            session,
            mesh.net("guidance"),
            mode=args.guidance_mode,
            command_rate_hz=args.command_rate_hz,
            footprint_rate_hz=args.footprint_rate_hz,
        ),
        log,
        other_cpus,
        stderr=log,
        own_session=True,
    )
    if args.foxglove is not None:
        live = node_command("foxglove", session, mesh.net("foxglove"), port=args.foxglove)
        procs["foxglove"] = spawn(live, log, other_cpus, stderr=log, own_session=True)
    procs["autopilot"] = spawn(
        node_command(
            "pilot",
            session,
            mesh.net("autopilot"),
            pilot="autopilot",
            standby=True,
            pilot_id=AUTOPILOT_ID,
        ),
        log,
        other_cpus,
        stderr=log,
        own_session=True,
    )


def fly(args) -> int:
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
        return 2
    if not sys.stdout.isatty():
        print("reentry fly: needs a terminal (stdout is not a tty)", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    mcap = args.mcap or os.path.join(args.out, f"{session}.mcap")
    rrd = None if args.no_rrd else (args.rrd or os.path.join(args.out, f"{session}.rrd"))
    log_path = os.path.join(args.out, f"{session}.log")
    roles = ["sim", "recorder", "guidance", "autopilot", "console"]
    roles += ["foxglove"] if args.foxglove is not None else []
    mesh = Mesh(roles, extra_connect=args.connect, router=args.router)
    ensure_kernels()  # before the console takes the terminal
    log = open(log_path, "ab")
    sim_out = tempfile.TemporaryFile()  # the sim's JSON summary
    procs: dict[str, subprocess.Popen] = {}
    link = None
    try:
        _start_nodes(args, session, mesh, procs, sim_out, log, mcap, rrd)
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
        link = ConsoleLink(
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
    finally:
        # the sim first (the recorder logs its last state and final status), then the
        # console's link (gone first, the sim would hand control to the autopilot), then the rest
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
        sessions.remove(session)
        log.close()
    sim_out.seek(0)
    summary = last_json_line(sim_out.read())
    sim_out.close()
    failed = {n: p.returncode for n, p in procs.items() if p.returncode not in (0, -2, 130)}
    try:
        _report(summary, mcap, rrd, log_path, failed)
    except OSError:
        pass  # the terminal is gone (hang-up): the files are the report
    return 1 if failed else 0


def _report(summary, mcap, rrd, log_path, failed) -> None:
    if summary is not None:
        if summary.get("outcome") == "flying":
            print("(quit before the end of entry: the figures are those at that moment)")
        print_summary(summary)
    print(f"flight log          {mcap}" + (f"  (Rerun: {rrd})" if rrd else ""))
    print(f"node output         {log_path}")
    for n, rc in failed.items():
        print(f"reentry fly: node {n} exited with {rc} (see {log_path})", file=sys.stderr)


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
