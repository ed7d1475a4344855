"""The predictor's rows that go non-finite: invalid trims, marked, never NaN."""

import math

import numpy as np

from guidance_node.predictor import Predictor, initial_state
from simnode.physics.layout import P_DENS_FACTOR
from simnode.scenario import load


def test_a_row_that_goes_non_finite_is_an_invalid_trim_with_a_finite_point():
    """Row 1 flies an air 1e308 times too dense: its drag overflows in the first step.
    It is numerical_error: not landed, not valid, flagged, its point the last finite
    state (here the start) instead of NaN, the variable named; rows 0 and 2 are the
    same as in a batch without it."""
    sc = load("lunar-return-capsule")
    pr = Predictor(sc)
    st = initial_state(sc)
    trims = [(20.0, 70.0), (20.0, 75.0), (20.0, 80.0)]

    def poison(P):
        P[1, P_DENS_FACTOR] = 1e308

    p = pr.predict(st, trims, slew=False, tune=poison)
    ref = pr.predict(st, trims, slew=False)
    assert p.outcome_name(1) == "numerical_error"
    assert list(p.numerical_error) == [False, True, False]
    assert not p.valid[1] and not p.landed[1]
    assert np.all(np.isfinite(p.lat_deg)) and np.all(np.isfinite(p.lon_deg))
    assert math.isclose(p.lat_deg[1], st["lat_deg"], abs_tol=1e-9)
    assert math.isclose(p.lon_deg[1], st["lon_deg"], abs_tol=1e-9)
    row = p.row(1)
    assert row["numerical_error"] == {"step": 1, "t_s": 0.0, "variable": "x[0] (rx_m)"}
    assert row["valid"] is False and all(
        math.isfinite(row[k]) for k in ("landing_lat_deg", "landing_lon_deg", "peak_load_g")
    )
    for i in (0, 2):
        assert p.row(i) == ref.row(i) and p.row(i)["numerical_error"] is None
        assert p.valid[i]


def test_a_non_finite_start_is_put_at_the_state_point():
    """A row whose start is already non-finite has no finite state to keep: its point
    is the state's (longitude in [-180, 180]), never NaN."""
    sc = load("lunar-return-capsule")
    pr = Predictor(sc)
    st = dict(initial_state(sc), heatsink_temp_k=float("nan"), lon_deg=185.0)
    p = pr.predict(st, [(20.0, 40.0)], slew=False)
    assert p.outcome_name(0) == "numerical_error"
    assert p.row(0)["numerical_error"]["variable"] == "x[7] (heatsink_temp_k)"
    assert math.isclose(p.lon_deg[0], -175.0) and math.isclose(p.lat_deg[0], st["lat_deg"])
