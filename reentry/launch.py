"""`reentry run`: one session's nodes as separate processes on one zenoh network.

The sim node listens on a free loopback port (peer mode, multicast scouting
off); the recorder and the pilot connect to it. The sim waits for them
before t = 0, so nothing is lost at the start. The run ends with the entry
(or Ctrl-C); the exit code is non-zero if any node failed.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import uuid

from . import bus

PY = sys.executable


def _spawn(args: list[str], stdout=None, cpus: set[int] | None = None) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([PY, "-m", *args], stdout=stdout, env=env)
    if cpus:
        try:
            os.sched_setaffinity(p.pid, cpus)
        except OSError:
            pass
    return p


def _cpu_plan(pin: bool) -> tuple[set[int] | None, set[int] | None]:
    """(sim's cpus, the other nodes' cpus). The lockstep loop is a ping-pong
    between processes: with the sim on a core of its own its caches stay warm
    (measured 1.4-1.7x the steps/s of letting the OS move them on 2 cores)."""
    if not pin or not hasattr(os, "sched_getaffinity"):
        return None, None
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        return None, None
    return {cpus[0]}, set(cpus[1:])


def run(args) -> int:
    from simnode.clock import parse_clock
    from simnode.profile import ProfileError
    from simnode.scenario import ScenarioError, load
    from pilot_console.pilots import from_spec
    try:
        load(args.scenario).with_rate(args.rate_hz)
        parse_clock(args.clock)
        from_spec(args.pilot)
    except (ScenarioError, ProfileError, ValueError) as e:
        print(f"reentry run: {e}", file=sys.stderr)
        return 2
    session = args.session or f"run-{uuid.uuid4().hex[:8]}"
    recording = bool(args.mcap or args.rrd)
    guided = args.pilot == "autopilot"
    roles = ["sim"] + (["recorder"] if recording else []) + (["guidance"] if guided else []) \
        + ["pilot"]
    # a full mesh on loopback: each node listens on its own port, connects to the others
    eps = {r: ([*args.listen] if r == "sim" and args.listen else [bus.free_tcp_endpoint()])
           for r in roles}

    def net(role):
        out = [a for ep in eps[role] for a in ("--listen", ep)]
        peers = [ep for r in roles if r != role for ep in eps[r]] + list(args.connect)
        return out + [a for ep in peers for a in ("--connect", ep)]
    wait_for = [r for r in roles if r != "sim"] + [r for r in args.wait_for if r not in roles]

    sim_cmd = ["simnode", args.scenario, "--clock", args.clock, "--session", session,
               "--authority", "pilot-1", "--wait-for", ",".join(wait_for), "--json", *net("sim")]
    if args.rate_hz:
        sim_cmd += ["--rate-hz", str(args.rate_hz)]
    sim_cpus, other_cpus = _cpu_plan(not args.no_pin)
    procs: dict[str, subprocess.Popen] = {"sim": _spawn(sim_cmd, subprocess.PIPE, sim_cpus)}
    if recording:
        rec = ["reentry.flightlog.recorder", "--session", session, *net("recorder")]
        if args.mcap:
            rec += ["--mcap", args.mcap]
        if args.rrd:
            rec += ["--rrd", args.rrd]
        procs["recorder"] = _spawn(rec, cpus=other_cpus)
    pilot_cmd = ["pilot_console.node", "--pilot", args.pilot, "--pilot-id", "pilot-1",
                 "--session", session, *net("pilot")]
    if guided:
        g_cmd = ["guidance_node.node", "--session", session, "--mode", args.guidance_mode,
                 *net("guidance")]
        if parse_clock(args.clock)[0] == "lockstep":
            # deterministic: a command every 2 s of sim time, a footprint every 20 s
            rate = args.rate_hz or load(args.scenario).rate_hz
            every = max(1, round(2.0 * rate))
            g_cmd += ["--lockstep", "--every-steps", str(every),
                      "--footprint-every-steps", str(10 * every)]
            pilot_cmd += ["--every-steps", str(every)]
        procs["guidance"] = _spawn(g_cmd, cpus=other_cpus)
    procs["pilot"] = _spawn(pilot_cmd, cpus=other_cpus)
    stopped_by_us: set[str] = set()
    interrupted = False
    try:
        out, _ = procs["sim"].communicate()
    except KeyboardInterrupt:
        interrupted = True
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        out, _ = procs["sim"].communicate()
    # the recorder ends by itself on the end of entry; the pilot with the sim
    for name, grace in (("recorder", 15.0), ("guidance", 5.0), ("pilot", 3.0)):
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
    failed = {n: p.returncode for n, p in procs.items()
              if p.returncode != 0 and n not in stopped_by_us}
    summary = None
    for line in reversed((out or b"").decode(errors="replace").splitlines()):
        if line.startswith("{"):
            summary = json.loads(line)
            break
    if summary is not None:
        summary["session"] = session
        summary["nodes_failed"] = failed
        if args.json:
            print(json.dumps(summary))
        else:
            from .cli import _print_summary
            _print_summary(summary)
    for n, rc in failed.items():
        print(f"reentry run: node {n} exited with {rc}", file=sys.stderr)
    if interrupted:
        return 130
    return 1 if failed or summary is None else 0


def add_args(ap) -> None:
    ap.add_argument("scenario", help="scenario file or preset name")
    ap.add_argument("--pilot", default="hold",
                    help="hold | profile:FILE | autopilot (flies the guidance node's command)")
    ap.add_argument("--clock", default="realtime", help="realtime | scaled:N | lockstep")
    ap.add_argument("--rate-hz", type=float, help="control rate (default: the scenario's, 50)")
    ap.add_argument("--session", help="session id (default: a fresh one)")
    ap.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                    help="the sim's zenoh endpoint (default: a free loopback port)")
    ap.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                    help="also connect to this endpoint (a router or another peer)")
    ap.add_argument("--mcap", help="write the flight log here")
    ap.add_argument("--rrd", help="write the Rerun recording here")
    ap.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    ap.add_argument("--guidance-mode", default="wingrove",
                    choices=("wingrove", "predictor-corrector"),
                    help="with --pilot autopilot: constant trims (1961) or the bank predictor-corrector")
    ap.add_argument("--wait-for", action="append", default=[], metavar="ROLE",
                    help="also hold t = 0 until a node of this role joins (e.g. observer, fuzz)")
    ap.add_argument("--no-pin", action="store_true",
                    help="do not pin the sim to one core and the other nodes to the rest")
