"""DIR/campaign.png: a campaign at a glance, three panels side by side.

1. Where the runs came down, over the nominal footprint (the area the vehicle can
   reach from the scenario's start in the nominal world, `guidance_node.reach`), in km
   downrange and crossrange along the nominal start's ground track, with the
   destination.
2. The CDF of the miss (with a destination, the 5 km requirement and p50 / p95
   marked), or, open loop or without a destination, of the distance from the mean
   landing point.
3. The histogram of the peak load against the vehicle's limit.
"""

from __future__ import annotations

import math

import numpy as np

from guidance_node.footprint import TrackFrame
from guidance_node.predictor import Predictor
from guidance_node.reach import vehicle_footprint
from reentry import montecarlo as mc

LANDING_COLOR = "#1f77b4"
FOOTPRINT_COLOR = "#d9e6f2"
LIMIT_COLOR = "#c0392b"


def _track(scenario) -> TrackFrame:
    st = scenario.start
    return TrackFrame(st.lat_deg, st.lon_deg, st.heading_deg, scenario.model.planet.radius_m)


def _rings_km(scenario) -> list[np.ndarray]:
    """The nominal footprint's outer rings, (n, 2) crossrange, downrange km each."""
    fp = vehicle_footprint(Predictor(scenario)).footprint
    frame = _track(scenario)
    out = []
    for ring in fp.boundaries or ([fp.boundary] if fp.boundary else []):
        if len(ring) < 3:
            continue
        lat, lon = np.array(ring, float).T
        a, c = frame.coords(lat, lon)
        out.append(np.stack([np.asarray(c) / 1e3, np.asarray(a) / 1e3], axis=1))
    return out


def _landings_km(scenario, rows) -> np.ndarray:
    """(n, 2) crossrange, downrange km of the runs with a finite landing point."""
    lat = np.array([mc._finite(r["landing_lat_deg"]) for r in rows], float)
    lon = np.array([mc._finite(r["landing_lon_deg"]) for r in rows], float)
    ok = np.isfinite(lat) & np.isfinite(lon)
    if not ok.any():
        return np.zeros((0, 2))
    a, c = _track(scenario).coords(lat[ok], lon[ok])
    return np.stack([np.asarray(c) / 1e3, np.asarray(a) / 1e3], axis=1)


def _map_panel(ax, scenario, rows, rings) -> None:
    for i, ring in enumerate(rings):
        ax.fill(
            ring[:, 0],
            ring[:, 1],
            color=FOOTPRINT_COLOR,
            ec="0.5",
            lw=0.8,
            label="nominal footprint" if i == 0 else None,
        )
    xy = _landings_km(scenario, rows)
    ax.scatter(
        xy[:, 0], xy[:, 1], s=9, color=LANDING_COLOR, zorder=3, label=f"landings ({len(xy)})"
    )
    dest = None
    if scenario.destination is not None:
        a, c = _track(scenario).coords(*scenario.destination)
        dest = (float(c) / 1e3, float(a) / 1e3)
        ax.plot(*dest, "+", color="black", ms=14, mew=1.6, zorder=4)
        ax.plot([], [], "+", color="black", label="destination")
    if len(xy):
        _close_up(ax, xy, dest)
    ax.set_xlabel("crossrange (km, + right of the nominal ground track)")
    ax.set_ylabel("downrange from the entry point (km)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.3, color="0.85")
    ax.legend(fontsize=8, loc="best")
    ax.set_title("where the runs came down", fontsize=9)


def _close_up(ax, xy: np.ndarray, dest) -> None:
    """An inset of the landings about the destination (or their mean), where the
    footprint's scale hides their spread; the 5 km requirement circle with a destination."""
    centre = np.array(dest) if dest is not None else xy.mean(axis=0)
    d = xy - centre
    half = 1.15 * max(float(np.max(np.abs(d))), 0.01)
    if dest is not None:
        half = max(half, 1.15 * mc.TARGET_MISS_M / 1e3)
    inset = ax.inset_axes((0.56, 0.05, 0.42, 0.42))
    inset.scatter(d[:, 0], d[:, 1], s=7, color=LANDING_COLOR, zorder=3)
    if dest is not None:
        th = np.linspace(0.0, 2.0 * math.pi, 181)
        r = mc.TARGET_MISS_M / 1e3
        inset.plot(r * np.cos(th), r * np.sin(th), color=mc.REQUIREMENT_COLOR, ls="--", lw=1.0)
    inset.plot(0.0, 0.0, "+", color="black", ms=10, mew=1.3)
    inset.set_xlim(-half, half)
    inset.set_ylim(-half, half)
    inset.set_aspect("equal")
    inset.tick_params(labelsize=7)
    inset.grid(True, lw=0.3, color="0.85")
    about = "the destination, the 5 km circle" if dest is not None else "their mean"
    inset.set_title(f"close-up: km about {about}", fontsize=7)


def _cdf_panel(ax, res: dict) -> None:
    rows = res["runs"]
    guided = res["destination"] is not None
    if guided:
        v = np.array([mc._finite(r["miss_m"], math.inf) for r in rows], float)
        what = "miss (km)"
    else:
        xy = np.array(
            [(r["downrange_m"], r["crossrange_m"]) for r in rows if r["downrange_m"] is not None],
            float,
        ).reshape(-1, 2)
        v = np.hypot(*(xy - xy.mean(axis=0)).T) if len(xy) else np.zeros(0)
        what = "distance from the mean landing point (km)"
    finite = np.sort(v[np.isfinite(v)]) / 1e3
    n = len(rows)
    if len(finite):
        ax.step(finite, np.arange(1, len(finite) + 1) / n, where="post", color=LANDING_COLOR)
        for q, ls in ((50, ":"), (95, "--")):
            x = float(np.percentile(v, q)) / 1e3 if np.isfinite(np.percentile(v, q)) else None
            if x is not None:
                ax.axvline(x, color="0.3", ls=ls, lw=1.0, label=f"p{q} {x:.3g} km")
    if guided:
        r_km = mc.TARGET_MISS_M / 1e3
        ax.axvline(r_km, color=mc.REQUIREMENT_COLOR, lw=1.4, label=f"requirement {r_km:g} km")
    top = max([*finite[-1:], mc.TARGET_MISS_M / 1e3 if guided else 0.0, 1e-3])
    ax.set_xlim(0.0, 1.08 * top)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel(what)
    ax.set_ylabel("fraction of the runs (-)")
    ax.grid(True, lw=0.3, color="0.85", which="both")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("how far: the cumulative distribution", fontsize=9)


def _load_panel(ax, res: dict) -> None:
    g = np.array([mc._finite(r["peak_load_g"]) for r in res["runs"]], float)
    g = g[np.isfinite(g)]
    limit = res["load_limit_g"]
    over = int(np.sum(g > limit))
    lo = min(float(g.min()) if len(g) else limit, limit) * 0.9
    hi = max(float(g.max()) if len(g) else limit, limit) * 1.05
    ax.hist(g, bins=min(40, max(8, len(g) // 4)), range=(lo, hi), color="0.55", ec="white")
    ax.axvline(limit, color=LIMIT_COLOR, lw=1.6, label=f"limit {limit:g} g: {over} run(s) over")
    ax.set_xlabel("peak load (g)")
    ax.set_ylabel("runs (-)")
    ax.grid(True, lw=0.3, color="0.85")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("peak load against the limit", fontsize=9)


def build_figure(res: dict, scenario):
    """The three panels of a campaign's result (`montecarlo.assemble`'s dict) flown from
    `scenario` (for its footprint and ground track)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(17.0, 5.6), layout="constrained")
    a, b, c = fig.subplots(1, 3, width_ratios=(1.25, 1.0, 1.0))
    _map_panel(a, scenario, res["runs"], _rings_km(scenario))
    _cdf_panel(b, res)
    _load_panel(c, res)
    head = (
        f"{res['scenario']}: {res['n_runs']} dispersed runs, {res['mode']}, seed "
        f"{res['seed']}, {res['workers']} worker(s), {res['wall_s']:.0f} s"
    )
    fig.suptitle(head + "\n" + mc._title(res).split("\n", 1)[1], fontsize=10)
    return fig


def draw_png(res: dict, path: str, scenario) -> None:
    build_figure(res, scenario).savefig(path, dpi=90)
