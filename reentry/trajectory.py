"""`reentry trajectory` and `reentry scenarios`: a scenario flown open loop, no bus;
the shipped presets; and the flight summary that `run` and `fly` print too.
"""

from __future__ import annotations

import csv
import json
import math
import sys

from reentry.summary import print_summary
from simnode.profile import Profile, ProfileError
from simnode.scenario import ScenarioError, load, preset_names
from simnode.sim.trajectory import CSV_COLUMNS, fly


def fail(msg: str, code: int = 2) -> int:
    print(f"reentry: {msg}", file=sys.stderr)
    return code


def add_trajectory_args(t) -> None:
    t.add_argument("scenario", help="scenario file or preset name (see `reentry scenarios`)")
    t.add_argument("--alpha-deg", type=float, help="initial/held angle of attack")
    t.add_argument("--bank-deg", type=float, help="initial/held bank angle")
    t.add_argument("--profile", help="command profile (CSV t_s,alpha_deg,bank_deg[,jettison])")
    t.add_argument("--csv", help="write the time history here")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.add_argument("--rate-hz", type=float, help="control rate, as the sim node's (default 50)")


def add_scenarios_args(s) -> None:
    pass


def trajectory_main(args) -> int:
    try:
        sc = load(args.scenario).with_rate(args.rate_hz)
        prof = Profile.load(args.profile) if args.profile else None
    except (ScenarioError, ProfileError) as e:
        return fail(str(e))
    for name in ("alpha_deg", "bank_deg"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            return fail(f"--{name.replace('_', '-')} must be a finite number, not {v}")
    veh = sc.model.vehicle
    if args.alpha_deg is not None and not veh.alpha_min_deg <= args.alpha_deg <= veh.alpha_max_deg:
        return fail(
            f"--alpha-deg {args.alpha_deg:g} is outside vehicle {veh.name!r}'s range "
            f"{veh.alpha_min_deg:g} to {veh.alpha_max_deg:g}"
        )
    if args.bank_deg is not None and abs(args.bank_deg) > veh.bank_max_deg:
        return fail(
            f"--bank-deg {args.bank_deg:g} is outside vehicle {veh.name!r}'s range "
            f"±{veh.bank_max_deg:g}"
        )
    summary, rows = fly(sc, args.alpha_deg, args.bank_deg, prof, record=bool(args.csv))
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    if args.json:
        print(json.dumps(summary))
    else:
        print_summary(summary)
    # the numbers of a flight the model could not hold are not to be used as results
    return 1 if summary["numerical_error"] else 0


def scenarios_main(args) -> int:
    for name in preset_names():
        sc = load(name)
        print(f"{name:28s} {sc.spec.meta.description}")
    return 0
