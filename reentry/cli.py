"""`reentry` command line: one entry point for every node and tool.

The command table names each command's module; a command's module is imported
when that command runs (or shows its --help), so that `reentry --help` imports
none of them.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import sys


@dataclasses.dataclass(frozen=True)
class Command:
    name: str
    module: str
    help: str
    main: str = "main"  # the module's entry point: main(args) -> exit code
    add_args: str = "add_args"  # and its arguments: add_args(parser)


COMMANDS = (
    Command(
        "trajectory",
        "reentry.trajectory",
        "fly a scenario open loop, no bus",
        main="trajectory_main",
        add_args="add_trajectory_args",
    ),
    Command(
        "scenarios",
        "reentry.trajectory",
        "list the shipped scenario presets",
        main="scenarios_main",
        add_args="add_scenarios_args",
    ),
    Command("sim", "simnode.sim.node", "the sim node"),
    Command(
        "pilot",
        "pilot_node.node",
        "a scripted pilot node (hold, profile:FILE, autopilot, human-model)",
    ),
    Command("guidance", "guidance_node.node", "the guidance node (footprint, recommended trim)"),
    Command("record", "flightlog.recorder", "record a session to MCAP (and Rerun)"),
    Command(
        "footprint",
        "guidance_node.cli",
        "landing area of constant trims (Figs. 21-22)",
        main="footprint_main",
    ),
    Command(
        "corridor",
        "guidance_node.corridor",
        "the entry corridor: overshoot to undershoot (Fig. 20)",
        main="corridor_main",
    ),
    Command(
        "montecarlo",
        "reentry.montecarlo_cli",
        "dispersed runs of the guidance (or open loop) on Dask, to Parquet",
    ),
    Command(
        "fuzz",
        "reentry.fuzz",
        "send hostile messages to every topic of a session (robustness testing)",
    ),
    Command(
        "secure-setup",
        "reentry.security",
        "credentials and zenoh configs for a session over a network: TLS, passwords, ACL",
    ),
    Command(
        "soak",
        "reentry.soak",
        "a long real-time session with guidance and autopilot: memory, overruns, a complete log",
    ),
    Command(
        "run",
        "reentry.launch",
        "sim + recorder + pilot (+ guidance) as processes on one zenoh network",
        main="run",
    ),
    Command(
        "replay",
        "flightlog.replay",
        "a flight log into Rerun (--rrd, --viewer) or back onto the bus (--bus)",
    ),
    Command(
        "resim",
        "flightlog.resim",
        "re-fly a flight log from its recorded inputs; the largest deviation",
    ),
    Command("log", "flightlog.logtool", "flight log info, export (CSV, Parquet)"),
    Command(
        "report",
        "flightlog.report",
        "the debrief of flight logs: scores, ground track, limits, attitude (one HTML file)",
    ),
    Command(
        "fly",
        "reentry.fly",
        "fly an entry yourself: sim, guidance, recorder and the console",
        main="fly",
    ),
    Command("console", "pilot_console.cli", "attach a console to a running session"),
    Command(
        "figures",
        "reentry.figures.cli",
        "the lecture's figures from the simulator, each with its table (DIR/index.html)",
    ),
    Command(
        "station",
        "pilot_console.station",
        "the pilot station in a browser, attached to a running session",
    ),
    Command(
        "foxglove",
        "flightlog.live",
        "serve a live session to Foxglove (WebSocket), with the MCAP's channels",
    ),
    Command(
        "router",
        "reentry.router",
        "a zenoh router that joins the hosts of a session (nodes take --router EP)",
    ),
)
NAMES = {c.name: c for c in COMMANDS}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command's name; the arguments of `command` only."""
    ap = argparse.ArgumentParser(prog="reentry", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="COMMAND")
    for c in COMMANDS:
        s = sub.add_parser(c.name, help=c.help, description=c.help)
        if c.name == command:
            mod = importlib.import_module(c.module)
            getattr(mod, c.add_args)(s)
            s.set_defaults(func=getattr(mod, c.main))
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # the command is the first word that is not an option (the top level has only -h)
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command if command in NAMES else None).parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:
        # an error the user can fix (a zenoh config, a router that does not answer): one
        # line, not a traceback
        if getattr(e, "user_error", False):
            print(f"reentry {args.cmd}: {e}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
