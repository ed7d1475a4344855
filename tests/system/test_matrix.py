"""Every shipped preset × every pilot, over the bus, in lockstep at 10 Hz.

`reentry run P --clock lockstep --rate-hz 10 --pilot X --json`: real processes
(sim, guidance when the pilot follows it, pilot) on zenoh. Each cell must
complete (exit 0, no node failed, no node holding for want of guidance, no
traceback) with the outcome of the table below. The open-loop cells (`hold`,
a bank `profile:`) must equal `reentry trajectory` at the same rate bit for
bit: every key of its summary, events included.

The outcomes are the physics': the lecture's glider and capsule land (they
have a destination and the guided pilots bring them in), the deorbit glider
coasts 13 min to the interface first; the ballistic plunge lands at ~167 g
(no lift: nothing to steer; it says `no_lift`); the UTIA transition drops its
drag body at the match point. The capsule flying the bank profile skips out.

The cells fly two at a time (a lockstep session keeps about one core busy), in the
background of the tests, each test waiting for its own cell: about 5 minutes on the
2-core machine (the deorbit glider's 32-minute flight and the gliders' guided cells
are the longest).
"""

import json
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest

from simnode.scenario import load, preset_names
from tests.conftest import BIN

PILOTS = ("hold", "profile", "autopilot", "autopilot-pc", "human-model")
LANDS = {p: "landed" for p in PILOTS}
EXPECTED = {  # preset -> pilot -> outcome
    "etkin-glider-earth": LANDS,
    # the bank profile (lift up at first, ±30° later) carries the capsule's lift up
    # through the pull-up at 11 km/s: it skips out, as `reentry trajectory` says too
    "lunar-return-capsule": {**LANDS, "profile": "skipped_out"},
    "mars-etkin-glider": LANDS,
    "ballistic-plunge": LANDS,
    "utia-transition": LANDS,
    "earth-deorbit-glider": LANDS,
}
# the guided pilots must bring the presets with a destination in (the autopilot's
# nominal misses: glider 2 m, capsule 0.55 km; the human model's p95 is in the README)
MISS_MAX_M = {
    ("etkin-glider-earth", "autopilot"): 1000.0,
    ("etkin-glider-earth", "autopilot-pc"): 1000.0,
    ("etkin-glider-earth", "human-model"): 1000.0,
    ("lunar-return-capsule", "autopilot"): 1000.0,
    ("lunar-return-capsule", "autopilot-pc"): 1000.0,
    ("lunar-return-capsule", "human-model"): 5000.0,
}
# keys of `reentry run --json` that `reentry trajectory --json` has not: the session's
RUN_ONLY = {"status", "session", "nodes_failed", "abort"}


def test_the_table_covers_every_preset():
    assert sorted(EXPECTED) == preset_names()


def _profile(tmp_path, preset):
    """A bank profile every vehicle can fly (α left at the scenario's trim)."""
    bmax = load(preset).model.vehicle.bank_max_deg
    b = min(30.0, bmax)
    f = tmp_path / f"{preset}.csv"
    f.write_text(f"t_s,alpha_deg,bank_deg\n0,,0\n40,,{b:g}\n120,,{-b:g}\n300,,0\n")
    return str(f)


def _spec(pilot, tmp_path, preset):
    if pilot == "profile":
        return ["--pilot", f"profile:{_profile(tmp_path, preset)}"]
    if pilot == "autopilot-pc":
        return ["--pilot", "autopilot", "--guidance-mode", "predictor-corrector"]
    return ["--pilot", pilot]


def _json(text):
    return json.loads(text.strip().splitlines()[-1])


def _fly(preset, pilot, tmp):
    """(the lockstep run, the open-loop trajectory of the same pilot or None)."""
    r = subprocess.run(
        [BIN, "run", preset, "--clock", "lockstep", "--rate-hz", "10", "--json"]
        + _spec(pilot, tmp, preset),
        capture_output=True,
        text=True,
        timeout=600,
    )
    t = None
    if pilot in ("hold", "profile"):
        extra = ["--profile", _profile(tmp, preset)] if pilot == "profile" else []
        t = subprocess.run(
            [BIN, "trajectory", preset, "--rate-hz", "10", "--json", *extra],
            capture_output=True,
            text=True,
            timeout=300,
        )
    return r, t


CELLS = [(preset, pilot) for preset in sorted(EXPECTED) for pilot in PILOTS]
WORKERS = 2  # the machine's cores: a lockstep cell keeps about one of them busy


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    """Every cell flown in the background, two at a time, in the tests' order: each
    test waits for its own cell only."""
    tmp = tmp_path_factory.mktemp("matrix")
    ex = ThreadPoolExecutor(WORKERS)
    try:
        yield {cell: ex.submit(_fly, *cell, tmp) for cell in CELLS}
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


@pytest.mark.parametrize("cell", CELLS, ids=lambda c: f"{c[0]}-{c[1]}")
def test_cell(cell, flights):
    preset, pilot = cell
    r, t = flights[cell].result(timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and "holding" not in r.stderr, r.stderr[-3000:]
    s = _json(r.stdout)
    assert s["nodes_failed"] == {} and s["abort"] is None
    assert s["outcome"] == EXPECTED[preset][pilot], s["outcome"]
    if (preset, pilot) in MISS_MAX_M:
        assert s["miss_m"] < MISS_MAX_M[preset, pilot], s["miss_m"]
    if t is not None:
        assert t.returncode == 0, t.stderr
        open_loop = _json(t.stdout)
        assert {k: v for k, v in s.items() if k not in RUN_ONLY} == open_loop
