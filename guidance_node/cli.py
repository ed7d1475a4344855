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

from guidance_node.footprint import footprint, unwrap_lon
from guidance_node.predictor import Predictor, initial_state
from guidance_node.steering import steer
from simnode.scenario import ScenarioError, load


def add_args(ap) -> None:
    ap.add_argument("scenario", help="scenario file or preset name (see `reentry scenarios`)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument(
        "--png", metavar="OUT", help="draw the footprint map (as the lecture's Fig. 22)"
    )
    ap.add_argument(
        "--n-alpha", type=int, default=9, help="α values across the vehicle's range (default 9)"
    )
    ap.add_argument(
        "--n-bank", type=int, default=13, help="σ values across ±the σ span (default 13)"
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


def run(scenario, n_alpha=9, n_bank=13, bank_span_deg=None, destination=None, threads=1):
    """(footprint, steering, result dict) at the scenario's start."""
    pred = Predictor(scenario, threads=threads)
    # load the compiled kernels once, so that compute_ms is the footprint's own time
    trim = (scenario.alpha_deg, scenario.bank_deg)
    pred.predict(initial_state(scenario), [trim] * (2 if threads > 1 else 1), slew=False)
    pred.trajectories = pred.batches = 0
    fp = footprint(
        pred, None, n_alpha, n_bank, destination=destination, bank_span_deg=bank_span_deg
    )
    st = None
    if fp.destination is not None:
        st = steer(pred, initial_state(scenario), fp.destination, footprint=fp, slew=False)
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
    if args.n_alpha < 1 or args.n_bank < 1 or args.n_alpha * args.n_bank > 20_000:
        return _fail("--n-alpha and --n-bank: at least 1 each, at most 20000 trims in all")
    if args.bank_span_deg is not None and not (0 <= args.bank_span_deg <= 180):
        return _fail("--bank-span-deg: a number from 0 to 180")
    fp, st, out = run(sc, args.n_alpha, args.n_bank, args.bank_span_deg, dest, args.threads)
    if args.png:
        try:
            draw(fp, st, args.png, title=sc.name)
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


# --------------------------------------------------------------------------- the map


def draw(fp, st, path: str, title: str = "") -> None:
    """The footprint as the lecture's Fig. 22: contour lines of constant α (solid) and of
    constant roll angle σ (dashed) over the map, the reachable area, the destination, the
    predicted landing point of the current trim and the recommended trim."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    lon0 = fp.plane.lon0
    fig, ax = plt.subplots(figsize=(13, 7.5))
    for ring in fp.boundaries:
        poly = [(lo, la) for la, lo in ring]
        ax.add_patch(Polygon(poly, closed=True, facecolor="#d8e6f3", edgecolor="none", zorder=0))
    if fp.boundary:
        b = fp.boundary + fp.boundary[:1]
        ax.plot(
            [p[1] for p in b],
            [p[0] for p in b],
            color="#1f3b73",
            lw=2.0,
            zorder=3,
            label="reachable area",
        )
    for c in fp.contours_alpha:
        for k, line in enumerate(c["lines"]):
            ax.plot([p[1] for p in line], [p[0] for p in line], color="#1f77b4", lw=1.0, zorder=2)
        if c["lines"]:
            longest = max(c["lines"], key=len)
            mid = longest[len(longest) // 2]
            ax.annotate(
                f"α {c['alpha_deg']:.0f}°",
                (mid[1], mid[0]),
                fontsize=7,
                color="#1f77b4",
                ha="center",
                va="bottom",
                zorder=5,
                bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7),
            )
    for c in fp.contours_bank:
        for line in c["lines"]:
            ax.plot(
                [p[1] for p in line],
                [p[0] for p in line],
                color="#c0392b",
                lw=0.8,
                ls="--",
                zorder=2,
            )
        if c["lines"]:
            # at the end of the line away from the short-range apex, where they spread out
            longest = max(c["lines"], key=len)
            ref = fp.edges.get("short", {"lat_deg": longest[-1][0], "lon_deg": longest[-1][1]})
            end = max(
                (longest[0], longest[-1]),
                key=lambda q: math.hypot(q[0] - ref["lat_deg"], q[1] - ref["lon_deg"]),
            )
            ax.annotate(
                f"σ {c['bank_deg']:+.0f}°",
                (end[1], end[0]),
                fontsize=7,
                color="#c0392b",
                ha="center",
                va="top",
                zorder=5,
                xytext=(0, -3),
                textcoords="offset points",
            )
    g = fp.grid
    bad = ~g.valid & g.landed
    if bad.any():
        ax.plot(
            unwrap_lon(g.lon_deg[bad], lon0),
            g.lat_deg[bad],
            "x",
            color="0.55",
            ms=4,
            zorder=1,
            label="over the load / heat limit",
        )
    # the edges of Fig. 21, each labelled outward from the middle of the area
    notes = (
        {
            "short": "g / heating limit",
            "long": "max L/D",
            "left": "max manoeuvre",
            "right": "max manoeuvre",
        }
        if fp.has_lift
        else dict.fromkeys(fp.edges, "no lift")
    )
    at: dict[tuple, list[str]] = {}
    for name, e in fp.edges.items():
        at.setdefault(
            (round(e["lon_deg"], 6), round(e["lat_deg"], 6), e["alpha_deg"], e["bank_deg"]), []
        ).append(notes[name])
    if g.valid.any():
        clon = float(np.mean(unwrap_lon(g.lon_deg[g.valid], lon0)))
        clat = float(np.mean(g.lat_deg[g.valid]))
    for (lo, la, a, b), names in at.items():
        dx, dy = lo - clon, la - clat
        n = math.hypot(dx, dy) or 1.0
        ax.annotate(
            " / ".join(dict.fromkeys(names)) + f"\n(α {a:.0f}°, σ {b:+.0f}°)",
            (lo, la),
            fontsize=7,
            color="#1f3b73",
            xytext=(26 * dx / n, 26 * dy / n),
            textcoords="offset points",
            ha="left" if dx >= 0 else "right",
            va="bottom" if dy >= 0 else "top",
            arrowprops=dict(arrowstyle="-", color="#1f3b73", lw=0.6),
            zorder=6,
        )
    c = fp.current
    ax.plot(
        unwrap_lon(c["landing_lon_deg"], lon0),
        c["landing_lat_deg"],
        "P",
        color="black",
        ms=9,
        zorder=7,
        label=f"predicted (current trim α {c['alpha_deg']:.0f}°, σ {c['bank_deg']:+.0f}°)",
    )
    if fp.destination is not None:
        ax.plot(
            unwrap_lon(fp.destination[1], lon0),
            fp.destination[0],
            "*",
            color="#e67e22",
            ms=16,
            mec="black",
            zorder=8,
            label="destination (" + ("inside" if fp.destination_inside else "outside") + ")",
        )
    if st is not None:
        ax.plot(
            unwrap_lon(st.predicted_lon_deg, lon0),
            st.predicted_lat_deg,
            "o",
            mfc="none",
            mec="#27ae60",
            mew=2,
            ms=12,
            zorder=8,
            label=f"recommended α {st.alpha_deg:.1f}°, σ {st.bank_deg:+.1f}° "
            f"(miss {st.predicted_miss_m / 1000:.2f} km)",
        )
        if not st.reachable and st.nearest_reachable is not None:
            nl = st.nearest_reachable
            ax.plot(
                unwrap_lon(nl[1], lon0),
                nl[0],
                "D",
                color="#27ae60",
                ms=6,
                zorder=8,
                label=f"nearest reachable ({st.reason})",
            )
    lat_mid = fp.plane.lat0
    c = max(math.cos(math.radians(lat_mid)), 0.2)
    ax.set_aspect(1.0 / c)
    ax.margins(0.16)
    # a footprint along a meridian or a parallel (a body without lift: one point and the
    # destination) has no height or width: each side at least 40 % of the other on the map
    # and 0.2°, so that the map stays readable
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    w_m, h_m = (x1 - x0) * c, y1 - y0
    side = max(w_m, h_m, 0.2)
    if w_m < 0.4 * side:
        xm, half = 0.5 * (x0 + x1), 0.2 * side / c
        ax.set_xlim(xm - half, xm + half)
    if h_m < 0.4 * side:
        ym, half = 0.5 * (y0 + y1), 0.2 * side
        ax.set_ylim(ym - half, ym + half)
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    ax.grid(True, lw=0.3, color="0.8")
    ax.set_title(
        f"{title}: footprint of constant trims (Wingrove & Coate; lecture Fig. 22)\n"
        f"{len(g)} trims, {int(g.valid.sum())} valid, {fp.compute_ms:.0f} ms, "
        f"density factor {fp.density_factor:.3f}",
        fontsize=10,
    )
    ax.plot([], [], color="#1f77b4", lw=1.0, label="constant α")
    ax.plot([], [], color="#c0392b", lw=0.8, ls="--", label="constant roll angle σ")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
