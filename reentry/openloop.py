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

import time

import numpy as np
import pyarrow as pa

from guidance_node.footprint import TrackFrame
from guidance_node.predictor import GUIDANCE_DT_S, landing_lat_lon
from reentry.montecarlo import OPEN_LOOP, truth_scenario
from reentry.runstore import SCHEMA, unflatten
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


def fly_table(scenario, dispersions: list, dt_s: float = GUIDANCE_DT_S) -> pa.Table:
    """The runs of `dispersions`, flown as one batch: their rows as one table of
    `runstore.SCHEMA`, built column by column from the kernel's arrays."""
    if not dispersions:
        return SCHEMA.empty_table()
    t0 = time.perf_counter()
    X, A, C, K, P = start_rows(scenario, dispersions)
    m = scenario.model
    max_steps = int(m.t_max_s / dt_s) + 10
    propagate_batch(X, A, C, K, P, m.lnrho, m.aero, dt_s, max_steps)
    lat, lon = landing_lat_lon(X)
    st = scenario.start
    frame = TrackFrame(st.lat_deg, st.lon_deg, st.heading_deg, m.planet.radius_m)
    along, cross = (np.asarray(v, float) for v in frame.coords(lat, lon))
    found = np.isfinite(lat) & np.isfinite(lon) & np.isfinite(along) & np.isfinite(cross)
    n = len(dispersions)
    wall = (time.perf_counter() - t0) / n
    d = np.array(
        [
            (x.density_factor, x.fpa_delta_deg, x.alpha_bias_deg, x.wind_mps, x.wind_from_deg)
            for x in dispersions
        ],
        float,
    )
    names = np.array(OUTCOME_NAMES)
    cols = {
        "run": [x.run for x in dispersions],
        "density_factor": d[:, 0],
        "fpa_delta_deg": d[:, 1],
        "alpha_bias_deg": d[:, 2],
        "wind_mps": d[:, 3],
        "wind_from_deg": d[:, 4],
        "entry_fpa_deg": st.fpa_deg + d[:, 1],
        "outcome": names[K[:, K_OUTCOME].astype(int)].tolist(),
        "downrange_m": pa.array(along, mask=~found),
        "crossrange_m": pa.array(cross, mask=~found),
        "landing_lat_deg": lat,
        "landing_lon_deg": lon,
        "peak_load_g": K[:, K_PEAK_LOAD],
        "t_peak_load_s": K[:, K_T_PEAK_LOAD],
        "peak_heat_rate_wpm2": K[:, K_PEAK_Q],
        "heat_load_jpm2": X[:, X_Q],
        "time_of_flight_s": K[:, K_T],
        "guidance_cycles": np.zeros(n, np.int64),
        "unconverged_cycles": np.zeros(n, np.int64),
        "guidance_errors": np.zeros(n, np.int64),
        "bank_reversals": np.zeros(n, np.int64),
        "last_reason": [REASON] * n,
        "wall_s": np.full(n, wall),
        "steer_ms_mean": np.zeros(n),
        "steer_ms_p95": np.zeros(n),
        "steer_ms_max": np.zeros(n),
    }
    for stem, over, longest, limit in (
        ("load", K_LOAD_OVER_S, K_LOAD_OVER_MAX_S, m.load_limit_g),
        ("heat_rate", K_HEAT_OVER_S, K_HEAT_OVER_MAX_S, m.heat_limit_wpm2),
    ):
        cols[f"{stem}_over_s"] = K[:, over]
        cols[f"{stem}_over_longest_s"] = np.where(K[:, over] > 0, K[:, longest], 0.0)
        cols[f"{stem}_limit"] = np.where(K[:, over] > 0, float(limit), 0.0)
    return pa.table(
        [cols[f.name] if f.name in cols else pa.nulls(n, f.type) for f in SCHEMA], schema=SCHEMA
    )


def fly_batch(scenario, dispersions: list, dt_s: float = GUIDANCE_DT_S) -> list[dict]:
    """The rows (`montecarlo.fly`'s keys) of the runs of `dispersions`, as one batch."""
    return [unflatten(r) for r in fly_table(scenario, dispersions, dt_s).to_pylist()]
