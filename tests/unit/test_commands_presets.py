"""Every command on every preset, as a user runs it: `reentry trajectory | footprint |
corridor | montecarlo PRESET`, with and without --json, each a subprocess of the installed
`reentry`. Each exits 0 and prints no traceback; each --json output is strict JSON (no NaN,
no Infinity) and validates against the JSON Schema kept beside its command, which the
package installs (pyproject's package-data).

Kept to about a minute on two shared cores: the 48 commands run two at a time (one per
core), the Monte Carlo with --runs 2 and its cheapest settings (the sim at 2 Hz, a guidance
command every 10 s: a guided glider run costs ~1 s, the rest is the process starting).
"""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from fnmatch import fnmatch
from importlib import resources
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator

from simnode.physics.layout import EVENT_NAMES, OUTCOME_NAMES
from simnode.scenario import preset_names

ROOT = Path(__file__).resolve().parents[2]
REENTRY = str(Path(sys.executable).with_name("reentry"))
PRESETS = preset_names()
# command -> (its extra arguments, the package and path of its output's schema)
COMMANDS = {
    "trajectory": ([], ("simnode.sim", "schemas/trajectory.schema.json")),
    "footprint": ([], ("guidance_node", "schemas/footprint.schema.json")),
    "corridor": ([], ("guidance_node", "schemas/corridor.schema.json")),
    "montecarlo": (
        # one worker a campaign: two cases run side by side
        "--runs 2 --rate-hz 2 --guidance-period-s 10 --no-progress --workers 1".split(),
        ("reentry", "schemas/montecarlo.schema.json"),
    ),
}
CASES = [(c, p, j) for c in COMMANDS for p in PRESETS for j in (False, True)]
WORKERS = 2  # the machine's cores


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


def _schema(command: str) -> dict:
    pkg, path = COMMANDS[command][1]
    return json.loads(resources.files(pkg).joinpath(path).read_text())


def _run(case):
    command, preset, as_json = case
    argv = [REENTRY, command, preset, *COMMANDS[command][0]] + (["--json"] if as_json else [])
    t0 = time.perf_counter()
    p = subprocess.run(argv, capture_output=True, text=True, timeout=300, cwd=ROOT)
    return p, time.perf_counter() - t0


@pytest.fixture(scope="module")
def runs():
    """Every case's (CompletedProcess, wall s), two subprocesses at a time."""
    with ThreadPoolExecutor(WORKERS) as ex:
        return dict(zip(CASES, ex.map(_run, CASES)))


def _id(case):
    return f"{case[0]}-{case[1]}" + ("-json" if case[2] else "")


@pytest.mark.parametrize("case", CASES, ids=_id)
def test_command_runs_on_the_preset(runs, case):
    command, preset, as_json = case
    p, _ = runs[case]
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout, p.stderr[-2000:]
    assert p.stdout.strip()
    if not as_json:
        assert preset in p.stdout  # every text summary names its scenario
        return
    lines = p.stdout.strip().splitlines()
    assert len(lines) == 1  # one JSON object, one line
    out = _strict_json(lines[0])
    errors = sorted(
        Draft202012Validator(_schema(command)).iter_errors(out), key=lambda e: list(e.absolute_path)
    )
    assert not errors, [
        f"{'/'.join(map(str, e.absolute_path))}: {e.message[:300]}" for e in errors[:5]
    ]
    assert out["scenario"] == preset


def test_the_schemas_are_schemas_and_name_what_the_code_names():
    for command in COMMANDS:
        Draft202012Validator.check_schema(_schema(command))
    tr = _schema("trajectory")
    assert tr["$defs"]["outcome"]["enum"] == list(OUTCOME_NAMES)
    assert tr["properties"]["events"]["items"]["properties"]["event"]["enum"] == list(EVENT_NAMES)
    for command in ("footprint", "montecarlo"):
        assert _schema(command)["$defs"]["outcome"]["enum"] == list(OUTCOME_NAMES)


def _mutants(command: str, out: dict):
    """(what, a copy of a real output broken in one way) that its schema must refuse."""

    def drop(d, *path):
        for k in path[:-1]:
            d = d[k]
        del d[path[-1]]

    def put(d, value, *path):
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value

    if command == "trajectory":
        edits = [
            ("missing outcome", drop, ("outcome",)),
            ("peak load a string", put, ("2.3", "peak_load_g")),
            ("steps a float", put, (1.5, "steps")),
            ("unknown outcome", put, ("crashed", "outcome")),
            ("numerical_error a string", put, ("x", "numerical_error")),
            ("unknown key", put, (1.0, "surprise_m")),
        ]
    elif command == "footprint":
        edits = [
            ("missing trims", drop, ("trims",)),
            ("a trim's valid a number", put, (1, "trims", 0, "valid")),
            ("a trim without its outcome", drop, ("trims", 0, "outcome")),
            ("destination_inside a string", put, ("yes", "destination_inside")),
            ("a boundary of two points", put, ([[0.0, 1.0], [1.0, 2.0]], "boundary")),
            ("recommended converged a number", put, (1, "recommended", "converged")),
            ("unknown key", put, (1.0, "surprise_m")),
        ]
    elif command == "corridor":
        edits = [
            ("missing width", drop, ("width_perigee_m",)),
            ("found a string", put, ("true", "found")),
            ("exists without perigees", put, (None, "overshoot_perigee_alt_m")),
            ("unknown key", put, (1.0, "surprise_m")),
        ]
    else:
        edits = [
            ("missing summary", drop, ("summary",)),
            ("n_runs a string", put, ("2", "n_runs")),
            ("a row without its outcome", drop, ("runs", 0, "outcome")),
            ("a miss as text", put, ("1 km", "runs", 0, "miss_m")),
            ("a row's unknown key", put, (1.0, "runs", 0, "surprise_m")),
            ("the summary without outcomes", drop, ("summary", "outcomes")),
        ]
    for what, f, args in edits:
        x = copy.deepcopy(out)
        if f is drop:
            drop(x, *args)
        else:
            put(x, *args)
        yield what, x


@pytest.mark.parametrize("command", list(COMMANDS))
def test_the_schemas_refuse_a_wrong_type_or_a_missing_key(runs, command):
    # the preset with a destination, a recommended trim and a corridor: all keys filled in
    case = (
        command,
        "etkin-glider-earth" if command != "corridor" else "lunar-return-capsule",
        True,
    )
    out = _strict_json(runs[case][0].stdout)
    v = Draft202012Validator(_schema(command))
    assert v.is_valid(out)
    for what, bad in _mutants(command, out):
        assert not v.is_valid(bad), what


def test_montecarlo_without_a_destination_flies(runs):
    """The presets without a destination fly and report the landing dispersion."""
    without = 0
    for preset in PRESETS:
        out = _strict_json(runs[("montecarlo", preset, True)][0].stdout)
        if out["destination"] is not None:
            continue
        without += 1
        ld = out["summary"]["landing"]
        assert ld["runs"] == 2 and math.isfinite(ld["max_from_mean_m"])
        assert all(r["guidance"]["last_reason"] == "no_destination" for r in out["runs"])
        text = runs[("montecarlo", preset, False)][0].stdout
        assert "landing dispersion  2 run(s) down" in text
    assert without >= 1


def test_footprint_of_the_ballistic_preset_is_one_point(runs):
    out = _strict_json(runs[("footprint", "ballistic-plunge", True)][0].stdout)
    assert out["has_lift"] is False and len(out["trims"]) == 1 and out["boundary"] == []


def test_the_schemas_install_with_the_package():
    """pyproject's package-data carries every schema file (else a wheel would ship none)."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"
    ]
    for command, (_, (pkg, path)) in COMMANDS.items():
        assert (ROOT / pkg.replace(".", "/") / path).is_file(), path
        assert any(fnmatch(path, g) for g in data.get(pkg, [])), (pkg, path)
