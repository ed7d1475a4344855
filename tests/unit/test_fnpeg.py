"""The predictor-corrector (guidance_node.fnpeg) and its kernel support (P_BANK_LAW)."""

import dataclasses
import math

import numpy as np
import pytest

from guidance_node import Predictor, steer
from guidance_node.predictor import initial_state
from reentry import montecarlo as mc
from simnode.physics.integrate import SCRATCH_SHAPE, advance, fly_rows, propagate_batch
from simnode.physics.laws import bank_law, limit_feedback
from simnode.physics.layout import (
    A_BANK,
    BANK_LAW_LINEAR,
    C_BANK,
    K_NEV,
    NP,
    P_BANK_LAW,
    P_BANK_MAX,
    P_BANK_RATE_MAX,
    P_LAW_NMAX,
    P_LAW_SIG0,
    P_LAW_SIGF,
    P_LAW_SIGN,
    P_LAW_TAU,
    P_LAW_TAUH,
    P_LAW_V0,
    P_LAW_VF,
)
from simnode.scenario import load

CAPSULE = "lunar-return-capsule"
GLIDER = "etkin-glider-earth"


@pytest.fixture(scope="module")
def capsule():
    return load(CAPSULE)


def _rows(sc, n=3):
    m = sc.model
    s = sc.start
    return [
        m.initial(s.alt_m, s.lat_deg, s.lon_deg, s.speed_mps, s.fpa_deg, s.heading_deg, 20.0, b)
        for b in np.linspace(30.0, 90.0, n)
    ], m


def test_law_slots_appended_and_off_by_default(capsule):
    assert NP == 51 and P_BANK_LAW == 40 and P_LAW_SIGN == 45 and P_LAW_TAUH == 49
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
    propagate_batch(
        X2,
        np.array([r[1] for r in rows]),
        np.array([r[2] for r in rows]),
        np.array([r[3] for r in rows]),
        P,
        m.lnrho,
        m.aero,
        2.0,
        10**8,
    )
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


def test_load_limit_feedback_or_reduced_bank(capsule):
    """A 7.5 g limit under the 8.1 g of the range solution. With the altitude-rate feedback
    (the default) it joins the law: the range is still nulled and the predicted peak held
    under 7.5 g. Without it (the earlier scheme) σ0 is reduced (more lift up) to hold the
    predicted peak and the answer is flagged: not converged, reason "limits"."""
    import dataclasses

    sc = dataclasses.replace(capsule, model=capsule.model.with_(load_limit_g=7.5))
    free = steer(
        Predictor(capsule), initial_state(capsule), capsule.destination, mode="predictor_corrector"
    )
    fb = steer(Predictor(sc), initial_state(sc), sc.destination, mode="predictor_corrector")
    old = steer(
        Predictor(sc),
        initial_state(sc),
        sc.destination,
        mode="predictor_corrector",
        pc_options={"limit_feedback": False},
    )
    assert free.peak_load_g > 7.5
    assert fb.converged and abs(fb.along_track_miss_m) < 100.0 and fb.peak_load_g <= 7.5
    assert old.peak_load_g <= 7.5 and old.reason == "limits" and not old.converged


def test_limit_feedback_law(capsule):
    """The kernel's feedback: nothing far from the limit; on a steep descent into a low
    limit, the bank is lifted toward lift up (cos σ raised by (ḣ_ref − ḣ)/(τ_h L/m)),
    its sign kept; lift up (0) at most."""
    m = capsule.model
    x, a, c, k = m.initial(60_000.0, 0.0, 0.0, 9_000.0, -4.0, 90.0, 20.0, -80.0)
    p = m.params()
    p[P_BANK_LAW], p[P_LAW_SIGN], p[P_LAW_TAU], p[P_LAW_TAUH] = BANK_LAW_LINEAR, -1.0, 10.0, 5.0
    bank = math.radians(-80.0)
    p[P_LAW_NMAX] = 50.0  # far above: the profile's bank as it is
    assert limit_feedback(x, a[0], bank, 0.0, p, m.lnrho, m.aero) == bank
    p[P_LAW_NMAX] = 3.0  # a 3 g limit, descending at 630 m/s
    b = limit_feedback(x, a[0], bank, 0.0, p, m.lnrho, m.aero)
    assert -math.radians(80.0) < b <= 0.0
    p[P_LAW_NMAX] = 0.5  # hopeless: full lift up
    assert limit_feedback(x, a[0], bank, 0.0, p, m.lnrho, m.aero) == 0.0


def test_limit_feedback_holds_a_steep_case():
    """A dispersed steep capsule entry (−6.9°: the Monte Carlo's ±0.2° twice over, with
    density ×1.3 and α −1°) breaks 10 g with the predicted-peak scheme alone and stays
    under it with the altitude-rate feedback. Measured (10 Hz): 10.02 g without, 9.72 g
    with."""
    # aimed at the preset's former destination (215 km left of the track), where it was
    # measured: the bank the plan needs, hence the load, depends on where it aims
    sc = dataclasses.replace(load(CAPSULE).with_rate(10.0), destination=(1.141, -160.099))
    d = mc.Dispersion(0, 1.3, -0.4, -1.0, 0.0, 270.0)
    old = mc.fly(sc, d, 2.0, mode="predictor-corrector", steer_options={"limit_feedback": False})
    new = mc.fly(sc, d, 2.0, mode="predictor-corrector")
    assert old["peak_load_g"] > 10.0 and "load_g" in old["limits_exceeded"]
    assert new["peak_load_g"] < 10.0 and new["limits_exceeded"] == {}
    assert new["outcome"] == "landed"


def test_closed_loop_nominal_capsule(capsule):
    """Measured: 30 m, 7.44 g, 4 reversals (wingrove: 553 m, 7.52 g, 2 reversals); the
    target is < 1 km."""
    r = mc.fly(capsule, None, 2.0, mode="predictor-corrector")
    assert r["outcome"] == "landed" and r["miss_m"] < 1000.0
    assert r["peak_load_g"] < 10.0 and r["limits_exceeded"] == {}
    assert r["guidance"]["steer_mode"] == "predictor_corrector"
    assert r["guidance"]["errors"] == 0 and r["destination_inside"]


def test_closed_loop_dispersed_capsule():
    """The first 4 dispersions of seed 0 at 10 Hz. The preset's destination lies well
    inside all four true footprints: measured 0.91, 0.09, 0.03, 0.18 km for runs 0-3,
    asserted < 1 km (the nominal target) for runs 0-2 and < 2.5 km (half the 5 km
    dispersed target) for run 3 (density 0.81, shallow by 0.15°), which measured 1.25 km
    when the destination lay 38 km inside the left edge. Run 3 aimed at an older
    destination of the preset, 240 km left of the track, is outside its true
    footprint: told the true world, the left one-sign plan that nulls the range lands
    4.9 km right of it, and the guidance lands at that edge: measured 4.38 km, asserted
    within 1 km of the reach it was left."""
    sc = load(CAPSULE).with_rate(10.0)
    for d in mc.draw(4, 0):
        r = mc.fly(sc, d, 2.0, mode="predictor-corrector")
        assert r["outcome"] == "landed" and r["guidance"]["errors"] == 0, d
        assert r["limits_exceeded"] == {} and r["destination_inside"], d
        assert r["miss_m"] < (1000.0 if d.run < 3 else 2500.0), (d, r["miss_m"])
    r = mc.fly(
        dataclasses.replace(sc, destination=(1.333, -160.216)), d, 2.0, mode="predictor-corrector"
    )
    assert r["outcome"] == "landed" and r["limits_exceeded"] == {}
    reach = r["reach"]
    assert not r["destination_inside"]
    over = min(abs(reach["cross_track_left_m"]), abs(reach["cross_track_right_m"]))
    assert 1000.0 < over and r["miss_m"] < over + 1000.0, (reach, r["miss_m"])


def test_closed_loop_glider_alpha_joins():
    """The glider, α in the corrector: nominal and the two dispersions (seed 0 runs 2
    and 4: density 1.19, α +0.7°, 0.2° steep; density 0.72, wind 32 m/s) that the
    bank-only corrector missed by 179 km and 52 km. Measured (10 Hz): 0.4, 3.8, 13 m;
    asserted < 1 km, the nominal target. The α bias is estimated from the measured L/D."""
    sc = load(GLIDER).with_rate(10.0)
    ds = mc.draw(5, 0)
    for d in (None, ds[2], ds[4]):
        r = mc.fly(sc, d, 2.0, mode="predictor-corrector")
        assert r["outcome"] == "landed" and r["miss_m"] < 1000.0, (d, r["miss_m"])
        assert r["limits_exceeded"] == {} and r["guidance"]["errors"] == 0
        if d is not None:
            # within 0.5°: run 4's 32 m/s wind, which tilts the drag, leaves it 0.36° off
            assert abs(r["guidance"]["alpha_bias_estimate_deg"] - d.alpha_bias_deg) < 0.5


def test_estimates_alpha_bias_and_resists_the_wind():
    """The capsule with an α bias of +1° only: the L/D estimate finds it (measured +0.98°)
    and the density estimate stays on 1 (it no longer absorbs the L/D error). The glider
    in a 50 m/s headwind: the wind-weighted density estimate ends within 7 % of the true
    1 (measured 1.057; unweighted, as before, 1.183) and the α bias within 0.4° of 0."""
    r = mc.fly(
        load(CAPSULE).with_rate(10.0),
        mc.Dispersion(0, 1.0, 0.0, 1.0, 0.0, 0.0),
        2.0,
        mode="predictor-corrector",
    )
    g = r["guidance"]
    assert abs(g["alpha_bias_estimate_deg"] - 1.0) < 0.1
    assert abs(g["density_estimate"] - 1.0) < 0.02
    r = mc.fly(
        load(GLIDER).with_rate(10.0),
        mc.Dispersion(0, 1.0, 0.0, 0.0, 50.0, 90.0),
        2.0,
        mode="predictor-corrector",
    )
    g = r["guidance"]
    assert abs(g["density_estimate"] - 1.0) < 0.07 and abs(g["alpha_bias_estimate_deg"]) < 0.4
    assert r["miss_m"] < 1000.0


def test_montecarlo_mode_runs(capsule):
    out = mc.run(
        capsule.with_rate(10.0), 1, seed=1, guidance_period_s=10.0, mode="predictor-corrector"
    )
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
