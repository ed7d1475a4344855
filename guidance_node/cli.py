"""`reentry footprint SCENARIO [--json] [--png OUT]`: the footprint at the scenario's start.

The lead wires it into reentry/cli.py:

    from guidance_node import cli as guidance_cli
    s = sub.add_parser("footprint", help="landing area of constant trims (Figs. 21-22)")
    guidance_cli.add_args(s)
    s.set_defaults(func=guidance_cli.footprint_main)

The trims start at rest at their (α, σ) at the scenario's start, as
`reentry trajectory SCENARIO --alpha-deg A --bank-deg S` does (which lands
within metres of the footprint's point: the same kernel at 0.01 s rather
than the guidance step of 2 s).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from guidance_node.picture import AXES, draw
from guidance_node.predictor import Predictor, initial_state
from guidance_node.reach import vehicle_footprint
from simnode.scenario import ScenarioError, load


def add_args(ap) -> None:
    ap.add_argument("scenario", help="scenario file or preset name (see `reentry scenarios`)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument(
        "--png", metavar="OUT", help="draw the footprint map (as the lecture's Fig. 22)"
    )
    ap.add_argument(
        "--axes",
        choices=AXES,
        default="track",
        help="the picture's axes: downrange / crossrange km along the ground track "
        "(default), or latlon",
    )
    ap.add_argument(
        "--n-alpha", type=int, default=9, help="α values across the vehicle's range (default 9)"
    )
    ap.add_argument(
        "--n-bank",
        type=int,
        help="σ values across ±the σ span (default 13); a vehicle steered in bank only: "
        "|σ| levels from 0 to its bank limit (default 37)",
    )
    ap.add_argument(
        "--bank-span-deg",
        type=float,
        help="σ grid across ±this (default the bank limit, at most 90°)",
    )
    ap.add_argument(
        "--destination",
        metavar="LAT,LON",
        help="destination (default the scenario's [destination])",
    )
    ap.add_argument(
        "--threads",
        type=_threads,
        default=1,
        help="numba threads for the trims' batches (default 1; the cores are free here)",
    )


def _threads(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a whole number of threads, at least 1")
    return n


def _fail(msg: str, code: int = 2) -> int:
    print(f"reentry: {msg}", file=sys.stderr)
    return code


def jsonable(obj):
    """obj with only JSON's types: numpy scalars and arrays as Python numbers, booleans
    and lists (a numpy bool is no `bool` to `json`, nor a numpy integer an `int`), tuples
    as lists, and non-finite floats as None (JSON has no NaN or infinity)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj) -> str:
    """One line of strict JSON (`jsonable`) of a command's result."""
    return json.dumps(jsonable(obj), allow_nan=False)


def _parse_dest(text: str):
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--destination {text!r}: expected LAT,LON in degrees") from None
    if not (math.isfinite(lat) and math.isfinite(lon) and -90 <= lat <= 90):
        raise ValueError(f"--destination {text!r}: latitude in [-90, 90], finite longitude")
    return lat, lon


def run(scenario, n_alpha=9, n_bank=None, bank_span_deg=None, destination=None, threads=1):
    """(footprint, steering, result dict) at the scenario's start."""
    pred = Predictor(scenario, threads=threads)
    # load the compiled kernels once, so that compute_ms is the footprint's own time
    trim = (scenario.alpha_deg, scenario.bank_deg)
    pred.predict(initial_state(scenario), [trim] * (2 if threads > 1 else 1), slew=False)
    pred.trajectories = pred.batches = 0
    reach = vehicle_footprint(
        pred,
        None,
        destination=destination,
        n_alpha=n_alpha,
        n_bank=n_bank,
        bank_span_deg=bank_span_deg,
    )
    fp, st = reach.footprint, reach.steering
    out = fp.to_dict()
    out["scenario"] = scenario.name
    out["vehicle"] = pred.vehicle.name
    out["recommended"] = st.to_dict() if st is not None else None
    return fp, st, out


def footprint_main(args) -> int:
    try:
        sc = load(args.scenario)
        dest = _parse_dest(args.destination) if args.destination else None
    except (ScenarioError, ValueError) as e:
        return _fail(str(e))
    n_bank = 13 if args.n_bank is None else args.n_bank
    if args.n_alpha < 1 or n_bank < 1 or args.n_alpha * n_bank > 20_000:
        return _fail("--n-alpha and --n-bank: at least 1 each, at most 20000 trims in all")
    if args.bank_span_deg is not None and not (0 <= args.bank_span_deg <= 180):
        return _fail("--bank-span-deg: a number from 0 to 180")
    fp, st, out = run(sc, args.n_alpha, args.n_bank, args.bank_span_deg, dest, args.threads)
    if args.png:
        try:
            draw(fp, st, args.png, title=sc.name, axes=args.axes)
        except OSError as e:
            return _fail(f"--png {args.png}: {e}")
    if args.json:
        print(dumps(out))
    else:
        _print(fp, st, sc)
    return 0


def _print(fp, st, sc) -> None:
    g = fp.grid
    print(f"scenario            {sc.name}")
    print(
        f"trims               {len(g)} ({len(fp.alphas_deg)} α × {len(fp.banks_deg)} σ), "
        f"{int(g.valid.sum())} valid, {int(g.skipped_out.sum())} skip out, "
        f"{int(g.over_load.sum())} over the load limit, "
        f"{int(g.over_heat.sum())} over the heat limit"
    )
    print(f"compute             {fp.compute_ms:.1f} ms")
    c = fp.current
    print(
        f"current trim        α {c['alpha_deg']:.1f}°, σ {c['bank_deg']:.1f}° → "
        f"{c['landing_lat_deg']:.3f}°, {c['landing_lon_deg']:.3f}° ({c['outcome']})"
    )
    if not fp.has_lift:
        print(
            "footprint           one landing point: no lift at any α of the vehicle's "
            "range (σ does not move it)"
        )
    for name, e in fp.edges.items() if fp.has_lift else ():
        print(
            f"{name + ' edge':20s}α {e['alpha_deg']:.1f}°, σ {e['bank_deg']:.1f}° → "
            f"{e['lat_deg']:.2f}°, {e['lon_deg']:.2f}° (bounded by "
            f"{', '.join(e['limited_by']) or 'the grid only'})"
        )
    if fp.destination is None:
        print("destination         none")
        return
    print(
        f"destination         {fp.destination[0]:.3f}°, {fp.destination[1]:.3f}° "
        f"({'inside' if fp.destination_inside else 'outside'} the footprint)"
    )
    if st is not None:
        print(
            f"recommended trim    α {st.alpha_deg:.2f}°, σ {st.bank_deg:.2f}° → "
            f"predicted miss "
            f"{st.predicted_miss_m / 1000:.2f} km, peak {st.peak_load_g:.2f} g, "
            f"{st.peak_heat_rate_wpm2 / 1e4:.1f} W/cm² ({st.iterations} iterations, "
            f"{st.trajectories} trajectories)"
        )
        if not st.reachable:
            print(f"out of reach        {st.reason}: {st.detail}")
