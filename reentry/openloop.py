"""Open-loop campaigns (`reentry montecarlo --open-loop`): dispersed constant trims,
no guidance, for corridor and footprint studies of many trajectories.

Each run is the world of its dispersion (`montecarlo.truth_scenario`: density factor,
wind, entry angle) flown from the scenario's start at the scenario's constant trim,
α + the run's α bias and σ, held from the start to the end. A chunk of runs is one
call of the batched kernel (`simnode.physics.integrate.propagate_batch`, the guidance
predictor's) at the guidance step `GUIDANCE_DT_S` (2 s): one row per run, each with its
own start state and parameters (the density factor and the wind are parameters of the
row; the atmosphere table is the scenario's).

The row of a run has the keys of `montecarlo.fly`'s row without a destination: the
landing point along and across the nominal start's ground track (`downrange_m`,
`crossrange_m`), no miss (nothing steers toward the destination), no guidance cycles
(`last_reason` "open_loop"); the summary is the landing dispersion
(`montecarlo.summarize_landings`). The 2 s step puts landings within 50 m of the
integrated truth (tests/validation/test_convergence.py); the sim's own step differs by
that much from these rows, not more.
"""

from __future__ import annotations

import math
import time

import numpy as np

from guidance_node.footprint import TrackFrame
from guidance_node.predictor import GUIDANCE_DT_S, landing_lat_lon
from reentry.montecarlo import OPEN_LOOP, truth_scenario
from simnode.physics.integrate import propagate_batch
from simnode.physics.layout import (
    K_HEAT_OVER_MAX_S,
    K_HEAT_OVER_S,
    K_LOAD_OVER_MAX_S,
    K_LOAD_OVER_S,
    K_OUTCOME,
    K_PEAK_LOAD,
    K_PEAK_Q,
    K_T,
    K_T_PEAK_LOAD,
    OUTCOME_NAMES,
    X_Q,
)

MODE = OPEN_LOOP
REASON = "open_loop"  # the guidance's `last_reason` of every open-loop row


def start_rows(scenario, dispersions: list) -> tuple:
    """Kernel rows (X, A, C, K, P) of the runs: each its world's start and parameters,
    at the scenario's trim plus its α bias."""
    rows, params = [], []
    for d in dispersions:
        truth = truth_scenario(scenario, d)
        rows.append(truth.initial(scenario.alpha_deg + d.alpha_bias_deg, scenario.bank_deg))
        params.append(truth.model.params())
    X, A, C, K = (np.array([r[i] for r in rows], dtype=float) for i in range(4))
    return X, A, C, K, np.array(params, dtype=float)


def fly_batch(scenario, dispersions: list, dt_s: float = GUIDANCE_DT_S) -> list[dict]:
    """The rows of the runs of `dispersions`, flown as one batch."""
    if not dispersions:
        return []
    t0 = time.perf_counter()
    X, A, C, K, P = start_rows(scenario, dispersions)
    m = scenario.model
    max_steps = int(m.t_max_s / dt_s) + 10
    propagate_batch(X, A, C, K, P, m.lnrho, m.aero, dt_s, max_steps)
    lat, lon = landing_lat_lon(X)
    st = scenario.start
    along, cross = TrackFrame(st.lat_deg, st.lon_deg, st.heading_deg, m.planet.radius_m).coords(
        lat, lon
    )
    wall = (time.perf_counter() - t0) / len(dispersions)
    return [
        _row(scenario, d, K[i], float(X[i, X_Q]), lat[i], lon[i], along[i], cross[i], wall)
        for i, d in enumerate(dispersions)
    ]


def _limits(k, model) -> dict:
    out = {}
    if k[K_LOAD_OVER_S] > 0:
        out["load_g"] = {
            "limit": model.load_limit_g,
            "duration_s": float(k[K_LOAD_OVER_S]),
            "longest_s": float(k[K_LOAD_OVER_MAX_S]),
        }
    if k[K_HEAT_OVER_S] > 0:
        out["heat_rate_wpm2"] = {
            "limit": model.heat_limit_wpm2,
            "duration_s": float(k[K_HEAT_OVER_S]),
            "longest_s": float(k[K_HEAT_OVER_MAX_S]),
        }
    return out


def _finite_or_none(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def _row(scenario, d, k, heat_load, lat, lon, along, cross, wall_s) -> dict:
    lat, lon = float(lat), float(lon)
    landed = math.isfinite(lat) and math.isfinite(lon)
    return {
        "run": d.run,
        "dispersion": {
            "density_factor": d.density_factor,
            "fpa_delta_deg": d.fpa_delta_deg,
            "alpha_bias_deg": d.alpha_bias_deg,
            "wind_mps": d.wind_mps,
            "wind_from_deg": d.wind_from_deg,
            "entry_fpa_deg": scenario.start.fpa_deg + d.fpa_delta_deg,
        },
        "outcome": OUTCOME_NAMES[int(k[K_OUTCOME])],
        "miss_m": None,
        "east_km": None,
        "north_km": None,
        "downrange_m": _finite_or_none(along) if landed else None,
        "crossrange_m": _finite_or_none(cross) if landed else None,
        "landing_lat_deg": lat,
        "landing_lon_deg": lon,
        "peak_load_g": float(k[K_PEAK_LOAD]),
        "t_peak_load_s": float(k[K_T_PEAK_LOAD]),
        "peak_heat_rate_wpm2": float(k[K_PEAK_Q]),
        "heat_load_jpm2": float(heat_load),
        "limits_exceeded": _limits(k, scenario.model),
        "time_of_flight_s": float(k[K_T]),
        "destination_inside": None,
        "reach": None,
        "guidance": {
            "steer_mode": None,
            "cycles": 0,
            "unconverged_cycles": 0,
            "errors": 0,
            "first_error": None,
            "bank_reversals": 0,
            "last_predicted_miss_m": None,
            "last_along_track_m": None,
            "last_cross_track_m": None,
            "last_reason": REASON,
            "density_estimate": None,
            "alpha_bias_estimate_deg": None,
        },
        "timing": {
            "wall_s": wall_s,
            "steer_ms_mean": 0.0,
            "steer_ms_p95": 0.0,
            "steer_ms_max": 0.0,
        },
    }
