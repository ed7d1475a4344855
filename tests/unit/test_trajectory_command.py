"""`reentry trajectory`: the headless command, as a user runs it (a real process)."""

import csv
import json
import subprocess

import pytest

from reentry.summary import print_summary
from simnode.scenario import load
from simnode.sim.simulation import Simulation
from simnode.sim.trajectory import fly
from tests.conftest import BIN

KEYS = (
    "outcome",
    "limits_exceeded",
    "peak_load_g",
    "t_peak_load_s",
    "peak_heat_rate_wpm2",
    "peak_rad_eq_temp_k",
    "heat_load_jpm2",
    "first_dip_alt_m",
    "time_of_flight_s",
    "range_m",
    "landing_lat_deg",
    "landing_lon_deg",
    "miss_m",
)


def _run(*args):
    return subprocess.run([BIN, "trajectory", *args], capture_output=True, text=True, timeout=300)


def test_json_summary_and_csv(tmp_path):
    out = tmp_path / "t.csv"
    r = _run("etkin-glider-earth", "--json", "--csv", str(out))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert all(k in s for k in KEYS)
    assert s["outcome"] == "landed" and s["limits_exceeded"] == {}
    assert 2.0 < s["peak_load_g"] < 2.5 and s["first_dip_alt_m"] > 70_000
    rows = list(csv.DictReader(out.open()))
    # one row per 50 Hz tick of 2 sub-steps (the last tick ends at the located end), plus t = 0
    assert len(rows) == -(-s["steps"] // 2) + 1
    assert float(rows[-1]["alt_m"]) == pytest.approx(30_480.0, abs=0.01)
    assert float(rows[-1]["lon_deg"]) == pytest.approx(s["landing_lon_deg"], abs=1e-9)


def test_plunge_reports_the_load_limit_and_its_duration():
    s = json.loads(_run("ballistic-plunge", "--json").stdout)
    assert s["outcome"] == "landed" and s["first_dip_alt_m"] is None
    lim = s["limits_exceeded"]["load_g"]
    assert lim["limit"] == 10.0 and 5.0 < lim["duration_s"] < 30.0
    assert 150 < s["peak_load_g"] < 175


def test_alpha_and_bank_overrides_change_the_flight():
    base = json.loads(_run("etkin-glider-earth", "--json").stdout)
    banked = json.loads(_run("etkin-glider-earth", "--json", "--bank-deg", "30").stdout)
    steep = json.loads(_run("etkin-glider-earth", "--json", "--alpha-deg", "90").stdout)
    assert (
        banked["landing_lat_deg"] < base["landing_lat_deg"] - 0.5
    )  # σ > 0 turns right: heading east, to the south
    assert steep["range_m"] < 0.5 * base["range_m"]  # L/D = 0 at 90°


def test_profile_is_sampled_at_tick_starts(tmp_path):
    """The command profile holds each row from its t_s (zero-order hold at the
    tick): the command-line result equals a Simulation fed the same commands."""
    prof = tmp_path / "p.csv"
    prof.write_text("t_s,alpha_deg,bank_deg,jettison\n0,63,0,0\n100.0,63,40,0\n300.01,50,-40,0\n")
    s = json.loads(_run("etkin-glider-earth", "--json", "--profile", str(prof)).stdout)
    sim = Simulation(load("etkin-glider-earth"))
    while not sim.done:
        t = sim.t_s
        if t >= 300.01 - 1e-9:
            sim.command(50.0, -40.0)
        elif t >= 100.0 - 1e-9:
            sim.command(63.0, 40.0)
        sim.tick()
    ref = sim.summary()
    assert s["landing_lat_deg"] == ref["landing_lat_deg"]
    assert s["landing_lon_deg"] == ref["landing_lon_deg"]
    assert s["time_of_flight_s"] == ref["time_of_flight_s"]


def test_utia_transition_jettisons_at_the_match_point():
    """Figs. 23-27: the drag body goes at the match point (lift + centrifugal =
    weight); afterwards the glider flies on at its clean L/D, and the heat
    load on the vehicle is lower than flying the same path without the body
    all the way at L/D 0.5 (the lecture's point: the body takes the energy)."""
    sc = load("utia-transition")
    s, rows = fly(sc, record=True)
    assert s["outcome"] == "landed" and s["jettison_t_s"] is not None
    names = [e["event"] for e in s["events"]]
    assert names.index("match_point") < names.index("jettison")
    before = [r for r in rows if r["t_s"] < s["jettison_t_s"]]
    after = [r for r in rows if r["t_s"] > s["jettison_t_s"] + 1]
    assert all(r["drag_body_attached"] for r in before)
    assert not any(r["drag_body_attached"] for r in after)
    assert 1.0 < s["peak_load_g"] < 10.0


def test_bad_arguments_are_clear_errors(tmp_path):
    r = _run("no-such-scenario")
    assert r.returncode == 2 and "no such file" in r.stderr and "Traceback" not in r.stderr
    r = _run("etkin-glider-earth", "--bank-deg", "nan")
    assert r.returncode == 2 and "finite" in r.stderr
    r = _run("etkin-glider-earth", "--alpha-deg", "5")
    assert r.returncode == 2 and "10 to 90" in r.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,alpha_deg\n0,abc\n")
    r = _run("etkin-glider-earth", "--profile", str(bad))
    assert r.returncode == 2 and "row 1" in r.stderr and "Traceback" not in r.stderr


def test_a_numerical_error_is_reported_with_its_step_and_variable(tmp_path):
    """A capsule whose heat sink is 1e-9 of its mass passes validation, but the fixed
    step cannot hold its temperature: the flight ends in step 2 with numerical_error.
    The JSON names the step, the time and the variable, the text says it in one line
    and the exit code is 1 (the figures are not a result)."""
    f = tmp_path / "thin-heat-sink.toml"
    f.write_text(
        '[vehicle]\npreset = "capsule"\nheatsink_mass_fraction = 1e-9\n'
        "[entry]\nspeed_mps = 11000.0\nfpa_deg = -6.5\n"
    )
    r = _run(str(f), "--json")
    assert r.returncode == 1, r.stderr
    s = json.loads(r.stdout)  # no NaN in it: json.loads would take one, so look
    assert "NaN" not in r.stdout and "Infinity" not in r.stdout
    assert s["outcome"] == "numerical_error"
    assert s["numerical_error"] == {"step": 2, "t_s": 0.01, "variable": "x[7] (heatsink_temp_k)"}
    r = _run(str(f))
    assert r.returncode == 1 and "Traceback" not in r.stderr
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("NUMERICAL ERROR")]
    assert len(lines) == 1 and "x[7] (heatsink_temp_k)" in lines[0] and "step 2" in lines[0]
    assert "last finite point" in r.stdout and "landing point" not in r.stdout
    ok = _run("etkin-glider-earth", "--json")
    assert ok.returncode == 0 and json.loads(ok.stdout)["numerical_error"] is None


def test_a_flight_stopped_before_the_end_is_not_called_a_landing(capsys):
    """The summary of a flight stopped mid-way (a console quit, Ctrl-C) gives the
    position at the stop and its distance to the destination, never a "landing point"
    and a "miss"; a landed flight keeps those words."""
    sim = Simulation(load("etkin-glider-earth").with_rate(10.0))
    for _ in range(3000):
        sim.tick()
    s = sim.summary()
    assert s["outcome"] == "flying"
    print_summary(s)
    out = capsys.readouterr().out
    assert "position at stop" in out and "to destination" in out
    assert "landing point" not in out and "\nmiss" not in out
    print_summary(fly(load("etkin-glider-earth").with_rate(10.0))[0])
    out = capsys.readouterr().out
    assert "landing point" in out and "\nmiss " in out
