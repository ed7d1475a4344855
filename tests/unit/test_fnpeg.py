"""The predictor-corrector (guidance_node.fnpeg) and its kernel support (P_BANK_LAW)."""
import math

import numpy as np
import pytest

from guidance_node import Predictor, montecarlo as mc, steer
from guidance_node.predictor import initial_state
from simnode.physics.integrate import SCRATCH_SHAPE, advance, bank_law, fly_rows, propagate_batch
from simnode.physics.layout import (A_BANK, BANK_LAW_LINEAR, C_BANK, K_NEV, NP, P_BANK_LAW,
                                    P_BANK_MAX, P_BANK_RATE_MAX, P_LAW_SIG0, P_LAW_SIGF,
                                    P_LAW_SIGN, P_LAW_V0, P_LAW_VF)
from simnode.scenario import load

CAPSULE = "lunar-return-capsule"


@pytest.fixture(scope="module")
def capsule():
    return load(CAPSULE)


def _rows(sc, n=3):
    m = sc.model
    s = sc.start
    return [m.initial(s.alt_m, s.lat_deg, s.lon_deg, s.speed_mps, s.fpa_deg, s.heading_deg,
                      20.0, b) for b in np.linspace(30.0, 90.0, n)], m


def test_law_slots_appended_and_off_by_default(capsule):
    assert NP == 46 and P_BANK_LAW == 40 and P_LAW_SIGN == 45
    p = capsule.model.params()
    assert p[P_BANK_LAW] == 0.0 and np.all(p[P_BANK_LAW:] == 0.0)


def test_law_off_is_bit_identical(capsule):
    """P_BANK_LAW = 0 with the other law slots set to anything: the same trajectories,
    bit for bit, as fly_rows of the same rows."""
    rows, m = _rows(capsule)
    X0, A0, K0 = fly_rows(m, rows, 2.0)
    P = np.tile(m.params(), (len(rows), 1))
    P[:, P_LAW_SIG0], P[:, P_LAW_SIGF], P[:, P_LAW_V0] = 1.0, 0.3, 11000.0
    P[:, P_LAW_VF], P[:, P_LAW_SIGN] = 1000.0, -1.0
    X = np.array([r[0] for r in rows])
    A = np.array([r[1] for r in rows])
    C = np.array([r[2] for r in rows])
    K = np.array([r[3] for r in rows])
    propagate_batch(X, A, C, K, P, m.lnrho, m.aero, 2.0, 10**8)
    assert np.array_equal(X, X0) and np.array_equal(A, A0) and np.array_equal(K, K0)
    # and a law row flies differently
    P[:, P_BANK_LAW] = BANK_LAW_LINEAR
    X2 = np.array([r[0] for r in rows])
    propagate_batch(X2, np.array([r[1] for r in rows]), np.array([r[2] for r in rows]),
                    np.array([r[3] for r in rows]), P, m.lnrho, m.aero, 2.0, 10**8)
    assert not np.array_equal(X2, X0)


def test_law_on_bank_follows_profile(capsule):
    """Step by step: the command is the law at the step's start state; the actual bank
    moves toward it within the rate limit and tracks it once the slew is done."""
    rows, m = _rows(capsule, 1)
    x, a, c, k = (np.array(r, float) for r in rows[0])
    p = m.params()
    p[P_BANK_LAW] = BANK_LAW_LINEAR
    s0, sf, v0, vf = math.radians(100.0), math.radians(40.0), 11000.0, 3000.0
    p[P_LAW_SIG0], p[P_LAW_SIGF], p[P_LAW_V0], p[P_LAW_VF], p[P_LAW_SIGN] = s0, sf, v0, vf, -1
    w, ev = np.empty(SCRATCH_SHAPE), np.empty((16, 3))
    dt = 0.1
    errs, t = [], 0.0
    for _ in range(4000):
        want = bank_law(x.copy(), p)
        v = float(np.linalg.norm(x[3:6]))
        ref = -min(max(s0 + (sf - s0) * (v0 - v) / (v0 - vf), 0.0), p[P_BANK_MAX])
        assert want == pytest.approx(ref, abs=1e-12)
        b_prev = a[A_BANK]
        k[K_NEV] = 0.0
        if advance(x, a, c, k, p, m.lnrho, m.aero, dt, 1, ev, w) == 0:
            break
        t += dt
        assert c[C_BANK] == want
        assert abs(a[A_BANK] - b_prev) <= p[P_BANK_RATE_MAX] * dt * (1 + 1e-9)
        if t > 30.0:
            errs.append(abs(a[A_BANK] - want))
    assert len(errs) > 100 and max(errs) < math.radians(0.5)


def test_steer_predictor_corrector_start(capsule):
    pr = Predictor(capsule)
    s = steer(pr, initial_state(capsule), capsule.destination, mode="predictor_corrector")
    assert s.mode == "predictor_corrector" and s.converged and s.outcome == "landed"
    assert abs(s.along_track_miss_m) <= 25.0 and s.peak_load_g < 10.0
    assert s.alpha_deg == pytest.approx(capsule.alpha_deg)
    assert 0.0 < abs(s.bank_deg) <= pr.vehicle.bank_max_deg
    with pytest.raises(ValueError):
        steer(pr, initial_state(capsule), capsule.destination, mode="nonsense")


def test_load_limit_reduces_bank(capsule):
    """A 7.5 g limit under the 8.1 g of the range solution: σ0 reduced (more lift up) to
    hold the predicted peak, flagged."""
    import dataclasses
    sc = dataclasses.replace(capsule, model=capsule.model.with_(load_limit_g=7.5))
    free = steer(Predictor(capsule), initial_state(capsule), capsule.destination,
                 mode="predictor_corrector")
    s = steer(Predictor(sc), initial_state(sc), sc.destination, mode="predictor_corrector")
    assert free.peak_load_g > 7.5
    assert s.peak_load_g <= 7.5 and abs(s.bank_deg) < abs(free.bank_deg)
    assert s.reason == "limits" and not s.converged


def test_closed_loop_nominal_capsule(capsule):
    """Measured: 308 m, 8.1 g, 2 reversals (wingrove: 21 m, 7.7 g)."""
    r = mc.fly(capsule, None, 2.0, mode="predictor-corrector")
    assert r["outcome"] == "landed" and r["miss_m"] < 1000.0
    assert r["peak_load_g"] < 10.0 and r["limits_exceeded"] == {}
    assert r["guidance"]["steer_mode"] == "predictor_corrector"
    assert r["guidance"]["errors"] == 0


def test_closed_loop_dispersed_capsule(capsule):
    """The first 4 dispersions of the scenario's seed. Measured: 389, 665, 674, 4897 m
    (run 3 is near the lateral reach: wingrove misses it by 26.7 km)."""
    for d in mc.draw(4, capsule.seed):
        r = mc.fly(capsule, d, 2.0, mode="predictor-corrector")
        assert r["outcome"] == "landed" and r["miss_m"] < 5000.0, (d, r["miss_m"])
        assert r["guidance"]["errors"] == 0


def test_montecarlo_mode_runs(capsule):
    out = mc.run(capsule.with_rate(10.0), 1, seed=1, guidance_period_s=10.0,
                 mode="predictor-corrector")
    assert out["mode"] == "predictor-corrector" and out["runs"][0]["outcome"] == "landed"
    assert out["runs"][0]["guidance"]["steer_mode"] == "predictor_corrector"


def test_node_mode_flag():
    import argparse

    from guidance_node import node
    ap = argparse.ArgumentParser()
    node.add_args(ap)
    assert ap.parse_args([]).mode == "wingrove"
    assert ap.parse_args(["--mode", "predictor-corrector"]).mode == "predictor-corrector"
    with pytest.raises(SystemExit):
        ap.parse_args(["--mode", "nonsense"])
    assert node.STEER_MODES["predictor-corrector"] == "predictor_corrector"
