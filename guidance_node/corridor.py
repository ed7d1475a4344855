"""The entry corridor (lecture Fig. 20): the band of entry angles that work.

Overshoot boundary: the shallowest entry that does not skip out even with
full negative lift (σ at the vehicle's bank limit, 180° for a capsule);
undershoot boundary: the steepest entry that breaks neither the load nor the
heat-rate limit even with full positive lift (σ = 0). The width is quoted as
the lecture does, in vacuum-perigee altitude: the difference of the
Keplerian perigees of the two boundary entries. The lecture: about 8 miles
for a ballistic lunar return, over 100 miles with lift modulation.

Each boundary is found by bisection on the entry angle, every probe a batch
of trajectories of the same kernel at the guidance step.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np

from guidance_node.cli import dumps
from guidance_node.predictor import GUIDANCE_DT_S
from simnode.physics.constants import MILE_M
from simnode.physics.frames import from_flight
from simnode.physics.integrate import fly_rows
from simnode.physics.layout import K_OUTCOME, K_PEAK_LOAD, K_PEAK_Q, OUT_SKIPPED_OUT
from simnode.physics.orbit import perigee_alt_m
from simnode.scenario import ScenarioError, load


def fly_angles(scenario, fpas_deg, bank_deg, alpha_deg):
    """The trackers (K) of the scenario flown at each entry angle, one batch."""
    sc = scenario
    rows = []
    for g in fpas_deg:
        s = replace(sc, start=replace(sc.start, fpa_deg=float(g)))
        rows.append(s.initial(alpha_deg, bank_deg))
    X, A, K = fly_rows(sc.model, rows, GUIDANCE_DT_S)
    return K


def _bisect(scenario, ok, lo, hi, bank, alpha, n_grid=48, iters=4, tol_deg=1e-4):
    """The boundary angle between lo (ok) and hi (not ok), |fpa| increasing: a
    grid of n_grid angles per round, in one batch each."""
    for _ in range(iters):
        g = np.linspace(lo, hi, n_grid)
        good = ok(fly_angles(scenario, g, bank, alpha))
        if good.all():
            return hi, False
        if not good[0]:
            return lo, False
        i = int(np.argmax(~good))
        lo, hi = g[i - 1], g[i]
        if abs(hi - lo) < tol_deg:
            break
    return 0.5 * (lo + hi), True


def corridor(scenario, alpha_deg: float | None = None) -> dict:
    t0 = time.perf_counter()
    sc = scenario
    m, v = sc.model, sc.model.vehicle
    alpha = sc.alpha_deg if alpha_deg is None else alpha_deg
    neg = v.bank_max_deg  # as far toward lift-down as the vehicle banks
    lim_load, lim_heat = m.load_limit_g, m.heat_limit_wpm2

    def captured(K):  # does not skip out
        return K[:, K_OUTCOME] != OUT_SKIPPED_OUT

    def within_limits(K):
        ok = K[:, K_PEAK_LOAD] <= lim_load
        if lim_heat > 0:
            ok &= K[:, K_PEAK_Q] <= lim_heat
        return ok

    # overshoot: shallow angles skip; find the first captured angle going steeper
    over, found_o = _bisect(sc, lambda K: ~captured(K), -0.05, -30.0, neg, alpha)
    # undershoot: shallow angles are within limits; find where they stop being
    under, found_u = _bisect(sc, within_limits, -0.05, -60.0, 0.0, alpha)

    def perigee(fpa):
        st = sc.start
        x6 = from_flight(
            st.alt_m, st.lat_deg, st.lon_deg, st.speed_mps, fpa, st.heading_deg, m.planet.radius_m
        )
        return perigee_alt_m(x6, m)

    out = {
        "scenario": sc.name,
        "vehicle": v.name,
        "speed_mps": sc.start.speed_mps,
        "entry_alt_m": sc.start.alt_m,
        "alpha_deg": alpha,
        "overshoot_fpa_deg": float(over),
        "overshoot_bank_deg": float(neg),
        "undershoot_fpa_deg": float(under),
        "undershoot_bank_deg": 0.0,
        "load_limit_g": lim_load,
        "heat_limit_wpm2": lim_heat or None,
        "found": bool(found_o and found_u),
    }
    if out["found"] and under < over:
        po, pu = perigee(over), perigee(under)
        out.update(
            width_deg=float(over - under),
            overshoot_perigee_alt_m=po,
            undershoot_perigee_alt_m=pu,
            width_perigee_m=po - pu,
            exists=True,
        )
    else:
        out.update(
            width_deg=0.0,
            overshoot_perigee_alt_m=None,
            undershoot_perigee_alt_m=None,
            width_perigee_m=0.0,
            exists=False,
        )
    out["compute_ms"] = (time.perf_counter() - t0) * 1e3
    return out


def corridor_main(args) -> int:

    try:
        sc = load(args.scenario)
    except ScenarioError as e:
        print(f"reentry corridor: {e}", file=sys.stderr)
        return 2
    c = corridor(sc, args.alpha_deg)
    if args.json:
        print(dumps(c))
        return 0
    print(
        f"entry corridor of {c['scenario']} ({c['vehicle']}, {c['speed_mps']:.0f} m/s at "
        f"{c['entry_alt_m'] / 1000:.1f} km)"
    )
    print(
        f"  overshoot  {c['overshoot_fpa_deg']:8.3f}°  (no skip-out with σ = "
        f"{c['overshoot_bank_deg']:g}°)"
    )
    print(
        f"  undershoot {c['undershoot_fpa_deg']:8.3f}°  (within {c['load_limit_g']:g} g"
        + (f" and {c['heat_limit_wpm2']:g} W/m²" if c["heat_limit_wpm2"] else "")
        + " with σ = 0°)"
    )
    if c["exists"]:
        print(
            f"  width      {c['width_deg']:8.3f}°  = {c['width_perigee_m'] / 1000:.1f} km "
            f"({c['width_perigee_m'] / MILE_M:.1f} mi) of vacuum perigee"
        )
    else:
        print("  no corridor: every angle that avoids skip-out breaks a limit")
    return 0


def add_args(ap) -> None:
    ap.add_argument("scenario")
    ap.add_argument("--alpha-deg", type=float, help="trim α (default: the scenario's)")
    ap.add_argument("--json", action="store_true")
