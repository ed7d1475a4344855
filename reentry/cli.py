"""`reentry` command line: one entry point for every node and tool."""
from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import sys


def _fail(msg: str, code: int = 2) -> int:
    print(f"reentry: {msg}", file=sys.stderr)
    return code


def _print_summary(s: dict) -> None:
    from simnode.physics.constants import FT_M, MILE_M, k_to_f
    ft = lambda m: f"{m:,.0f} m ({m / FT_M:,.0f} ft)" if m is not None else "none"
    print(f"scenario            {s['scenario']}")
    print(f"outcome             {s['outcome']}")
    print(f"time of flight      {s['time_of_flight_s']:.1f} s")
    print(f"peak load           {s['peak_load_g']:.2f} g at {s['t_peak_load_s']:.1f} s")
    print(f"peak heat rate      {s['peak_heat_rate_wpm2'] / 1e4:.1f} W/cm²")
    print(f"peak rad-eq temp    {s['peak_rad_eq_temp_k']:.0f} K ({k_to_f(s['peak_rad_eq_temp_k']):.0f} °F)")
    print(f"heat load           {s['heat_load_jpm2'] / 1e7:.2f} kJ/cm²")
    print(f"first dip           {ft(s['first_dip_alt_m'])}")
    print(f"range               {s['range_m'] / 1000:,.1f} km ({s['range_m'] / MILE_M:,.0f} mi)")
    ne = s.get("numerical_error")
    where = "last finite point" if ne else "landing point    "
    print(f"{where}   {s['landing_lat_deg']:.4f}°, {s['landing_lon_deg']:.4f}°")
    if s["miss_m"] is not None:
        print(f"miss                {s['miss_m'] / 1000:,.2f} km")
    for name, d in s["limits_exceeded"].items():
        print(f"LIMIT EXCEEDED      {name} > {d['limit']:g} for {d['duration_s']:.1f} s "
              f"(longest {d['longest_s']:.1f} s)")
    if ne:
        print(f"NUMERICAL ERROR     {ne['variable']} went non-finite in physics step "
              f"{ne['step']} (from t = {ne['t_s']:.2f} s): the flight ended at the last "
              f"finite state; the figures above are up to there")


def cmd_trajectory(args) -> int:
    from simnode.profile import Profile, ProfileError
    from simnode.scenario import ScenarioError, load
    from simnode.sim.trajectory import CSV_COLUMNS, fly
    try:
        sc = load(args.scenario).with_rate(args.rate_hz)
        prof = Profile.load(args.profile) if args.profile else None
    except (ScenarioError, ProfileError) as e:
        return _fail(str(e))
    for name in ("alpha_deg", "bank_deg"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            return _fail(f"--{name.replace('_', '-')} must be a finite number, not {v}")
    veh = sc.model.vehicle
    if args.alpha_deg is not None and not veh.alpha_min_deg <= args.alpha_deg <= veh.alpha_max_deg:
        return _fail(f"--alpha-deg {args.alpha_deg:g} is outside vehicle {veh.name!r}'s range "
                     f"{veh.alpha_min_deg:g} to {veh.alpha_max_deg:g}")
    if args.bank_deg is not None and abs(args.bank_deg) > veh.bank_max_deg:
        return _fail(f"--bank-deg {args.bank_deg:g} is outside vehicle {veh.name!r}'s range "
                     f"±{veh.bank_max_deg:g}")
    summary, rows = fly(sc, args.alpha_deg, args.bank_deg, prof, record=bool(args.csv))
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(summary)
    # the numbers of a flight the model could not hold are not to be used as results
    return 1 if summary["numerical_error"] else 0


def cmd_scenarios(args) -> int:
    from simnode.scenario import load, preset_names
    for name in preset_names():
        sc = load(name)
        print(f"{name:28s} {sc.spec.meta.description}")
    return 0


# the nodes and tools that bring their own arguments: (command, module, entry point, help)
COMMANDS = (
    ("sim", "simnode.sim.node", "main", "the sim node"),
    ("pilot", "pilot_node.node", "main",
     "a scripted pilot node (hold, profile:FILE, autopilot, human-model)"),
    ("guidance", "guidance_node.node", "main", "the guidance node (footprint, recommended trim)"),
    ("record", "flightlog.recorder", "main", "record a session to MCAP (and Rerun)"),
    ("footprint", "guidance_node.cli", "footprint_main",
     "landing area of constant trims (Figs. 21-22)"),
    ("corridor", "guidance_node.corridor", "corridor_main",
     "the entry corridor: overshoot to undershoot (Fig. 20)"),
    ("montecarlo", "reentry.montecarlo", "main",
     "dispersed closed-loop runs of the guidance"),
    ("fuzz", "reentry.fuzz", "main",
     "send hostile messages to every topic of a session (robustness testing)"),
    ("secure-setup", "reentry.security", "main",
     "credentials and zenoh configs for a session over a network: TLS, passwords, ACL"),
    ("soak", "reentry.soak", "main",
     "a long real-time session with guidance and autopilot: memory, overruns, a complete log"),
    ("run", "reentry.launch", "run",
     "sim + recorder + pilot (+ guidance) as processes on one zenoh network"),
    ("replay", "flightlog.replay", "main",
     "a flight log into Rerun (--rrd, --viewer) or back onto the bus (--bus)"),
    ("resim", "flightlog.resim", "main",
     "re-fly a flight log from its recorded inputs; the largest deviation"),
    ("log", "flightlog.logtool", "main", "flight log info, export (CSV, Parquet)"),
    ("fly", "reentry.fly", "fly", "fly an entry yourself: sim, guidance, recorder and the console"),
    ("console", "pilot_console.cli", "main", "attach a console to a running session"),
)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="reentry", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("trajectory", help="fly a scenario open loop, no bus")
    t.add_argument("scenario", help="scenario file or preset name (see `reentry scenarios`)")
    t.add_argument("--alpha-deg", type=float, help="initial/held angle of attack")
    t.add_argument("--bank-deg", type=float, help="initial/held bank angle")
    t.add_argument("--profile", help="command profile (CSV t_s,alpha_deg,bank_deg[,jettison])")
    t.add_argument("--csv", help="write the time history here")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.add_argument("--rate-hz", type=float, help="control rate, as the sim node's (default 50)")
    t.set_defaults(func=cmd_trajectory)
    s = sub.add_parser("scenarios", help="list the shipped scenario presets")
    s.set_defaults(func=cmd_scenarios)

    for name, module, func, help_ in COMMANDS:
        mod = importlib.import_module(module)
        s = sub.add_parser(name, help=help_)
        mod.add_args(s)
        s.set_defaults(func=getattr(mod, func))
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
