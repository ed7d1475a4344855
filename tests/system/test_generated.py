"""Scenarios nobody here wrote: 20 generated (`reentry.scenariogen`), flown closed loop.

17 in process through the nodes' own objects (`reentry.closedloop`, two worker
processes at a time), 3 over the bus as processes (`reentry run FILE --clock
lockstep`), whose summaries must equal the in-process flight's bit for bit.
Every one must complete: end as a flight ends (landed, skipped out, ground
impact: not aborted, not a numerical error), guidance answering every step it
owes (a command per 20 steps and the end; the pilot never holding for want of
it), in the reasons of the contract. The miss targets are the bench's (`python -m bench scenarios`).
"""

import functools
import json
import multiprocessing
import subprocess
from concurrent.futures import ProcessPoolExecutor

import pytest

from contract import messages as M
from reentry import scenariogen
from tests.conftest import BIN

SEEDS = range(20)
OVER_THE_BUS = (1, 4, 7)  # a capsule above the interface, a capsule, a glider
REASONS = set(M.GuidanceReason.__args__) | {"steered"}


@functools.cache
def _gen(seed):
    return scenariogen.generate(seed)


def _check(g, r, mode):
    assert r.complete, (g.name, r.outcome, g.toml)
    assert r.pilot_holding_steps == 0, g.toml
    assert set(r.reasons) <= REASONS
    assert r.reasons.get("ended") == 1
    if g.above_interface:
        assert r.reasons.get("coast", 0) > 0
    if g.kind == "none":
        assert set(r.reasons) <= {"no_destination", "no_lift", "coast", "ended"}


def test_the_seeds_cover_the_space():
    gs = [_gen(s) for s in SEEDS]
    assert {g.planet for g in gs} >= {"earth", "mars", "venus"}
    assert {g.kind for g in gs} == {"inside", "outside", "none"}
    assert any(g.above_interface for g in gs) and any(g.bank_only for g in gs)
    assert len({g.toml for g in gs}) == len(gs)
    # a seed is a scenario
    assert scenariogen.generate(19).toml == gs[19].toml


IN_PROCESS = [s for s in SEEDS if s not in OVER_THE_BUS]
WORKERS = 2  # the machine's cores


def _mode(seed):
    return "wingrove" if seed % 2 == 0 else "predictor-corrector"


@pytest.fixture(scope="module")
def in_process():
    """Every in-process flight in the background, two worker processes (fresh
    interpreters: nothing of this one's threads forked), each test waiting for its own."""
    ex = ProcessPoolExecutor(WORKERS, mp_context=multiprocessing.get_context("spawn"))
    try:
        yield {seed: ex.submit(scenariogen.fly, _gen(seed), _mode(seed)) for seed in IN_PROCESS}
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


@pytest.mark.parametrize("seed", IN_PROCESS)
def test_generated_in_process(seed, in_process):
    g = _gen(seed)
    mode = _mode(seed)
    r = in_process[seed].result(timeout=600)
    _check(g, r, mode)
    print(seed, g.planet, g.vehicle, g.kind, r.outcome, r.miss_m, r.reasons)


@pytest.mark.parametrize("seed", OVER_THE_BUS)
def test_generated_over_the_bus(seed, tmp_path):
    from reentry import closedloop

    g = _gen(seed)
    f = tmp_path / f"{g.name}.toml"
    f.write_text(g.toml)
    r = subprocess.run(
        [
            BIN,
            "run",
            str(f),
            "--clock",
            "lockstep",
            "--rate-hz",
            "10",
            "--pilot",
            "autopilot",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "holding" not in r.stderr and "Traceback" not in r.stderr, r.stderr[-3000:]
    bus_summary = json.loads(r.stdout.strip().splitlines()[-1])
    here = closedloop.fly(g.scenario(), "autopilot").summary
    assert {
        k: v
        for k, v in bus_summary.items()
        if k not in ("status", "session", "nodes_failed", "abort")
    } == here
    assert bus_summary["outcome"] in scenariogen.COMPLETE
