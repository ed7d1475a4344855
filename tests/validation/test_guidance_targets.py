"""Guidance to a target, closed loop without a bus: the sim flies, the guidance logic
watches its states (density estimate from the sensed load), re-steers every 20 s and
commands the recommended constant trim — the lecture's point (Fig. 19 and the Navigation
section): errors in density are only taken out by closing the loop.

The world's density is off by a factor the guidance is not told. The glider (α and σ)
lands within 1 km; the capsule (bank only: the constant |σ| that matches the range, its
sign reversed past the lateral deadband, here re-steered only every 20 s) nulls the
along-track error but keeps a cross-track residual of a few km (measured 1.1 and 5.0 km),
still a fraction of the open-loop miss.

The footprint's compute time is measured by `python -m bench guidance`.
"""

import dataclasses

import pytest

from guidance_node import Predictor, steer
from guidance_node.results import SteeringMemory
from simnode.physics.frames import great_circle_m
from simnode.scenario import load
from simnode.sim.simulation import Simulation
from simnode.sim.trajectory import fly

PERIOD_S = 20.0
STOP_ALT_M = 40_000.0  # below this the guidance leaves the last command standing


def _world(name, dest, factor):
    sc = load(name).with_rate(10.0)
    return dataclasses.replace(sc, model=sc.model.with_(density_factor=factor), destination=dest)


def _closed_loop(sc, dest):
    sim = Simulation(sc)
    pr = Predictor(sc)
    next_t, start, cycles, memory = 0.0, None, [], SteeringMemory()
    while not sim.done:
        obs = sim.observe()
        pr.update(obs)
        if obs["t_s"] >= next_t and obs["alt_m"] > STOP_ALT_M:
            st = steer(pr, obs, dest, start=start, memory=memory)
            start = (st.alpha_deg, st.bank_deg)
            sim.command(st.alpha_deg, st.bank_deg)
            cycles.append(st)
            next_t += PERIOD_S
        sim.tick()
    s = sim.summary()
    miss = great_circle_m(
        s["landing_lat_deg"], s["landing_lon_deg"], *dest, sc.model.planet.radius_m
    )
    return float(miss), s, cycles, pr


def _open_loop_miss(sc, dest):
    """The trim planned at the start on the nominal atmosphere, flown without feedback."""
    plan = steer(Predictor(sc), destination=dest)
    s, _ = fly(sc, plan.alpha_deg, plan.bank_deg)
    return float(
        great_circle_m(s["landing_lat_deg"], s["landing_lon_deg"], *dest, sc.model.planet.radius_m)
    )


@pytest.mark.parametrize("dest,factor", [((1.5, 33.0), 1.2), ((5.0, 60.0), 0.8)])
def test_glider_lands_on_target_through_a_density_error(dest, factor):
    sc = _world("etkin-glider-earth", dest, factor)
    miss, s, cycles, pr = _closed_loop(sc, dest)
    open_miss = _open_loop_miss(sc, dest)
    print(
        f"glider → {dest}, density ×{factor}: closed loop {miss:.0f} m, open loop "
        f"{open_miss / 1000:.1f} km, estimate {pr.density_factor:.4f}, {len(cycles)} cycles, "
        f"{sum(c.trajectories for c in cycles)} trajectories"
    )
    assert s["outcome"] == "landed" and s["limits_exceeded"] == {}
    assert miss < 1_000.0 < 20 * 1_000.0 < open_miss
    assert pr.density_factor == pytest.approx(factor, rel=0.01)
    assert all(c.reachable for c in cycles)


@pytest.mark.parametrize("dest,factor", [((4.672, -156.146), 1.2), ((0.111, -152.476), 0.9)])
def test_capsule_closes_the_along_track_error(dest, factor):
    sc = _world("lunar-return-capsule", dest, factor)
    miss, s, cycles, pr = _closed_loop(sc, dest)
    open_miss = _open_loop_miss(sc, dest)
    print(
        f"capsule → {dest}, density ×{factor}: closed loop {miss / 1000:.2f} km, open loop "
        f"{open_miss / 1000:.1f} km, estimate {pr.density_factor:.4f}"
    )
    assert s["outcome"] == "landed" and s["limits_exceeded"] == {}
    assert all(c.mode == "bank_only" and c.alpha_deg == sc.alpha_deg for c in cycles)
    assert miss < 15_000.0 and miss < 0.25 * open_miss
    assert pr.density_factor == pytest.approx(factor, rel=0.01)
