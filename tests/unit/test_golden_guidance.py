"""Guidance's outputs, locked with tolerances: the footprint guidance publishes
(`reach.vehicle_footprint`) and the command of the six presets at three instants (the start, and a third and two thirds of the open-loop flight
at the scenario's trim), against tests/golden/guidance.json.

The file was taken before the footprint's Python was vectorised and compiled for speed,
and is never retaken for speed work: the same trims and landing points (the kernel's,
to the bit), every boundary vertex within 1 m, every command within 1e-9 degrees. A
change that means to change a footprint retakes its entry with the reason in its
commit message (`python -m tests.unit.test_golden_guidance --retake`).
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from guidance_node.predictor import Predictor
from guidance_node.reach import vehicle_footprint
from guidance_node.results import SteeringMemory
from guidance_node.steering import steer
from simnode.physics.frames import great_circle_m
from simnode.scenario import load, preset_names
from simnode.sim.simulation import Simulation
from tests.locks import field_differences

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "guidance.json"
FRACTIONS = (0.0, 1 / 3, 2 / 3)
# exact: the grid's trims and the kernel's landings, outcomes and edges
EXACT = (
    "alphas_deg",
    "banks_deg",
    "landing_lat_deg",
    "landing_lon_deg",
    "outcome",
    "destination_inside",
    "edges",
)
# held to a tolerance that speed work must meet (the module's doc): the outline is
# traced, simplified and refined in other orders of operations as it gets faster,
# and the commands are solved from it
BOUNDARY_TOL_M = 1.0
COMMAND_TOL_DEG = 1e-9


def _states(preset: str):
    """The states at FRACTIONS of the open-loop flight at the trim (10 Hz ticks)."""
    sc = load(preset).with_rate(10.0)
    sim = Simulation(sc)
    rows = [sim.state_message()]
    while not sim.done:
        sim.tick()
        rows.append(sim.state_message())
    flying = [s for s in rows if s.phase != "ended"]
    return sc, [flying[min(len(flying) - 1, int(f * len(flying)))] for f in FRACTIONS]


def _case(preset: str) -> list[dict]:
    sc, states = _states(preset)
    out = []
    for f, st in zip(FRACTIONS, states):
        pr = Predictor(sc)
        fp = vehicle_footprint(pr, None if f == 0.0 else st).footprint
        row = {
            "t_s": st.t_ns * 1e-9,
            "alphas_deg": [float(a) for a in fp.alphas_deg],
            "banks_deg": [float(b) for b in fp.banks_deg],
            "landing_lat_deg": [float(v) for v in fp.grid.lat_deg],
            "landing_lon_deg": [float(v) for v in fp.grid.lon_deg],
            "outcome": [int(v) for v in fp.grid.outcome],
            "boundaries": fp.boundaries,
            "destination_inside": fp.destination_inside,
            "edges": {k: [e["alpha_deg"], e["bank_deg"]] for k, e in fp.edges.items()},
            "commands": {},
        }
        if sc.destination is not None:
            for mode in ("auto", "predictor_corrector"):
                s = steer(
                    Predictor(sc), None if f == 0.0 else st, mode=mode, memory=SteeringMemory()
                )
                row["commands"][mode] = [s.alpha_deg, s.bank_deg, s.reason]
        out.append(row)
    return out


def _ring_distance_m(a, b, radius_m) -> float:
    """The largest distance from a vertex of ring a to the nearest vertex of ring b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    worst = 0.0
    for lat, lon in a:
        d = great_circle_m(lat, lon, b[:, 0], b[:, 1], radius_m)
        worst = max(worst, float(np.min(d)))
    return worst


@pytest.fixture(scope="module")
def golden():
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("preset", sorted(preset_names()))
def test_guidance_outputs_unchanged(preset, golden):
    want = golden[preset]
    got = _case(preset)
    radius_m = load(preset).model.planet.radius_m
    for w, g in zip(want, got, strict=True):
        at = f"{preset} t={w['t_s']:.1f} s"
        exact = [k for k in EXACT if g[k] != w[k]]
        assert not exact, f"{at}: " + "; ".join(
            f"{k}{line}" for k in exact for line in field_differences(w[k], g[k])
        )
        assert len(g["boundaries"]) == len(w["boundaries"]), at
        for rg, rw in zip(g["boundaries"], w["boundaries"]):
            d = max(_ring_distance_m(rg, rw, radius_m), _ring_distance_m(rw, rg, radius_m))
            assert d <= BOUNDARY_TOL_M, f"{at}: boundary moved {d:.3f} m"
        assert set(g["commands"]) == set(w["commands"]), at
        for mode, (a, b, reason) in w["commands"].items():
            ga, gb, gr = g["commands"][mode]
            assert math.isclose(ga, a, abs_tol=COMMAND_TOL_DEG), (at, mode, ga, a)
            assert math.isclose(gb, b, abs_tol=COMMAND_TOL_DEG), (at, mode, gb, b)
            assert gr == reason, (at, mode)


def _retake() -> None:
    data = {p: _case(p) for p in sorted(preset_names())}
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(data, separators=(",", ":")) + "\n")
    print(f"{GOLDEN}: {GOLDEN.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__" and "--retake" in sys.argv:
    _retake()
