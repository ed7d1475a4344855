"""Scenario files: every shipped preset loads, a file overrides a preset's values,
and every class of broken file is refused with one message naming the file,
the key, the value found and what is allowed (issue: "a test for each class")."""

import os
import subprocess
import sys
from importlib import resources

import pytest

from simnode.physics.vehicles import VEHICLES
from simnode.scenario import Scenario, ScenarioError, load, preset_names

BIN = os.path.join(os.path.dirname(sys.executable), "reentry")

# a minimal valid [entry] table, appended to files broken elsewhere
ENTRY = "[entry]\nspeed_mps = 7900.0\nfpa_deg = -3.0\n"
ORBIT = "[orbit]\naltitude_m = 321869.0\n"
DEORBIT = "[deorbit]\ndv_mps = 120.0\n"


def write(tmp_path, text, name="broken.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def refused(tmp_path, text, name="broken.toml") -> tuple[str, str]:
    """load() on the file must raise ScenarioError; return (path, message)."""
    p = write(tmp_path, text, name)
    with pytest.raises(ScenarioError) as ei:
        load(p)
    msg = str(ei.value)
    assert "\n" not in msg, f"not one line: {msg!r}"
    assert str(p) in msg, f"file not named: {msg!r}"
    # no chained internal exception leaks into a traceback
    assert ei.value.__cause__ is None
    return str(p), msg


# (id, file text, dotted key, offending value (its repr is looked for) or NO_VALUE,
#  [words saying what is allowed])
NO_VALUE = object()
BROKEN = [
    # --- missing key
    ("missing-speed", "[entry]\nfpa_deg = -3.0\n", "entry.speed_mps", NO_VALUE, ["a number > 0"]),
    (
        "missing-fpa",
        "[entry]\nspeed_mps = 7900.0\n",
        "entry.fpa_deg",
        NO_VALUE,
        ["a number ≥ -90 and ≤ 90"],
    ),
    (
        "missing-dest-lon",
        "[destination]\nlat_deg = 1.0\n" + ENTRY,
        "destination.lon_deg",
        NO_VALUE,
        ["a number ≥ -180 and ≤ 360"],
    ),
    (
        "missing-drag-body-area",
        "[vehicle.drag_body]\nmass_kg = 3.0\n" + ENTRY,
        "vehicle.drag_body.cd_area_m2",
        NO_VALUE,
        ["a number > 0"],
    ),
    (
        "missing-deorbit-dv",
        ORBIT + "[deorbit]\npitch_deg = 1.0\n",
        "deorbit.dv_mps",
        NO_VALUE,
        ["a number > 0"],
    ),
    # --- unknown name
    (
        "unknown-planet",
        "[planet]\nname = 'pluto'\n" + ENTRY,
        "planet.name",
        "pluto",
        ["one of", "'earth'", "'mars'", "'venus'", "'jupiter'"],
    ),
    (
        "unknown-vehicle",
        "[vehicle]\npreset = 'rocket'\n" + ENTRY,
        "vehicle.preset",
        "rocket",
        ["one of", "'etkin-glider'", "'capsule'", "'ballistic'", "'custom'"],
    ),
    (
        "unknown-atmosphere",
        "[planet]\natmosphere = 'standard'\n" + ENTRY,
        "planet.atmosphere",
        "standard",
        ["one of", "'us1976'", "'exponential'"],
    ),
    (
        "unknown-gravity",
        "[planet]\ngravity = 'flat'\n" + ENTRY,
        "planet.gravity",
        "flat",
        ["one of", "'inverse_square'"],
    ),
    (
        "unknown-jettison",
        "[vehicle.drag_body]\ncd_area_m2 = 3.0\njettison = 'never'\n" + ENTRY,
        "vehicle.drag_body.jettison",
        "never",
        ["one of", "'command'", "'match_point'"],
    ),
    # --- wrong type
    (
        "type-string-for-number",
        "[entry]\nspeed_mps = 'fast'\nfpa_deg = -3.0\n",
        "entry.speed_mps",
        "fast",
        ["a number"],
    ),
    (
        "type-bool-for-number",
        "[entry]\nspeed_mps = true\nfpa_deg = -3.0\n",
        "entry.speed_mps",
        True,
        ["a number"],
    ),
    (
        "type-string-for-bool",
        "[planet]\nrotating = 'yes'\n" + ENTRY,
        "planet.rotating",
        "yes",
        ["true or false"],
    ),
    ("type-number-for-table", "entry = 3\n", "entry", 3, ["a table with keys", "speed_mps"]),
    (
        "type-float-for-int",
        "[dispersions]\nseed = 1.5\n" + ENTRY,
        "dispersions.seed",
        1.5,
        ["a whole number ≥ 0"],
    ),
    ("type-number-for-string", "[meta]\nname = 3\n" + ENTRY, "meta.name", 3, ["a string"]),
    (
        "type-short-aero-row",
        "[vehicle]\npreset = 'custom'\nmass_kg = 1.0\narea_m2 = 1.0\n"
        "aero_table = [[0.0, 0.1], [10.0, 0.2, 1.0]]\n" + ENTRY,
        "vehicle.aero_table.0",
        [0.0, 0.1],
        ["a list of exactly 3 items", "a number"],
    ),
    (
        "type-string-in-aero-row",
        "[vehicle]\npreset = 'custom'\nmass_kg = 1.0\narea_m2 = 1.0\n"
        "aero_table = [[0.0, 0.1, 'x'], [10.0, 0.2, 1.0]]\n" + ENTRY,
        "vehicle.aero_table.0.2",
        "x",
        ["a number"],
    ),
    # --- value out of range
    (
        "range-negative-speed",
        "[entry]\nspeed_mps = -5.0\nfpa_deg = -3.0\n",
        "entry.speed_mps",
        -5.0,
        ["a number > 0"],
    ),
    (
        "range-zero-speed",
        "[entry]\nspeed_mps = 0.0\nfpa_deg = -3.0\n",
        "entry.speed_mps",
        0.0,
        ["a number > 0"],
    ),
    (
        "range-fpa",
        "[entry]\nspeed_mps = 7900.0\nfpa_deg = -95.0\n",
        "entry.fpa_deg",
        -95.0,
        ["≥ -90", "≤ 90"],
    ),
    (
        "range-lat",
        "[entry]\nspeed_mps = 7900.0\nfpa_deg = -3.0\nlat_deg = 91.0\n",
        "entry.lat_deg",
        91.0,
        ["≥ -90", "≤ 90"],
    ),
    (
        "range-heading",
        "[entry]\nspeed_mps = 7900.0\nfpa_deg = -3.0\nheading_deg = 360.0\n",
        "entry.heading_deg",
        360.0,
        ["≥ 0", "< 360"],
    ),
    (
        "range-density-factor",
        "[dispersions]\ndensity_factor = 20.0\n" + ENTRY,
        "dispersions.density_factor",
        20.0,
        ["≥ 0.1", "≤ 10"],
    ),
    (
        "range-emissivity",
        "[vehicle]\nemissivity = 1.5\n" + ENTRY,
        "vehicle.emissivity",
        1.5,
        ["> 0", "≤ 1"],
    ),
    ("range-dt", "[sim]\ndt_max_s = 2.0\n" + ENTRY, "sim.dt_max_s", 2.0, ["> 0", "≤ 1"]),
    (
        "range-nan",
        "[entry]\nspeed_mps = nan\nfpa_deg = -3.0\n",
        "entry.speed_mps",
        float("nan"),
        ["a finite number > 0"],
    ),
    (
        "range-inf",
        "[entry]\nspeed_mps = inf\nfpa_deg = -3.0\n",
        "entry.speed_mps",
        float("inf"),
        ["a finite number > 0"],
    ),
    (
        "range-minus-inf",
        "[entry]\nspeed_mps = 7900.0\nfpa_deg = -inf\n",
        "entry.fpa_deg",
        float("-inf"),
        ["a finite number ≥ -90"],
    ),
    (
        "range-nan-unbounded",
        ORBIT + "[deorbit]\ndv_mps = 120.0\ndv_error_mps = nan\n",
        "deorbit.dv_error_mps",
        float("nan"),
        ["a finite number"],
    ),
    (
        "range-start-below-end",
        "[entry]\nspeed_mps = 7900.0\nfpa_deg = -3.0\naltitude_m = 100.0\n",
        "entry.altitude_m",
        100.0,
        ["above the end-of-entry altitude"],
    ),
    (
        "range-orbit-below-interface",
        "[orbit]\naltitude_m = 1000.0\n" + DEORBIT,
        "orbit.altitude_m",
        1000.0,
        ["a number > the entry interface"],
    ),
    # --- unknown keys
    (
        "unknown-key",
        ENTRY + "speeed = 3\n",
        "entry.speeed",
        3,
        ["allowed here", "speed_mps", "fpa_deg"],
    ),
    (
        "unknown-table",
        ENTRY + "[bogus]\nx = 1\n",
        "bogus",
        {"x": 1},
        ["allowed here", "planet", "vehicle", "entry", "orbit", "deorbit"],
    ),
    (
        "unknown-nested-key",
        "[vehicle.drag_body]\ncd_area_m2 = 3.0\nfoo = 1\n" + ENTRY,
        "vehicle.drag_body.foo",
        1,
        ["allowed here", "cd_area_m2", "jettison"],
    ),
    (
        "unknown-key-with-inf",
        ENTRY + "speeed = inf\n",
        "entry.speeed",
        float("inf"),
        ["allowed here", "speed_mps"],
    ),
    # --- tables that do not go together
    (
        "entry-and-orbit",
        ENTRY + ORBIT + DEORBIT,
        "orbit",
        {"altitude_m": 321869.0},
        ["either [entry] or [orbit] with [deorbit], not both"],
    ),
    (
        "entry-and-deorbit",
        ENTRY + DEORBIT,
        "deorbit",
        {"dv_mps": 120.0},
        ["either [entry] or [orbit] with [deorbit], not both"],
    ),
    # --- planet / atmosphere
    (
        "exponential-without-rho0",
        "[planet]\natmosphere = 'exponential'\nscale_height_m = 7000.0\n" + ENTRY,
        "planet.rho0_kgpm3",
        NO_VALUE,
        ["a number > 0", "'exponential'"],
    ),
    (
        "exponential-without-scale-height",
        "[planet]\natmosphere = 'exponential'\nrho0_kgpm3 = 1.2\n" + ENTRY,
        "planet.scale_height_m",
        NO_VALUE,
        ["a number > 0", "'exponential'"],
    ),
    (
        "rho0-without-exponential",
        "[planet]\nrho0_kgpm3 = 1.2\n" + ENTRY,
        "planet.rho0_kgpm3",
        1.2,
        ["no value unless planet.atmosphere = 'exponential'"],
    ),
    (
        "us1976-on-mars",
        "[planet]\nname = 'mars'\natmosphere = 'us1976'\n[entry]\nspeed_mps = 3400.0\nfpa_deg = -3.0\n",
        "planet.atmosphere",
        "us1976",
        ["'etkin1961'", "'modern'", "'exponential'", "mars"],
    ),
    # --- vehicle
    (
        "custom-without-mass",
        "[vehicle]\npreset = 'custom'\narea_m2 = 1.0\ncd = 1.0\n" + ENTRY,
        "vehicle.mass_kg",
        NO_VALUE,
        ["a number > 0", "'custom'"],
    ),
    (
        "custom-without-area",
        "[vehicle]\npreset = 'custom'\nmass_kg = 100.0\ncd = 1.0\n" + ENTRY,
        "vehicle.area_m2",
        NO_VALUE,
        ["a number > 0", "'custom'"],
    ),
    (
        "custom-without-aero",
        "[vehicle]\npreset = 'custom'\nmass_kg = 100.0\narea_m2 = 1.0\n" + ENTRY,
        "vehicle.cd",
        NO_VALUE,
        ["`cd`", "aero_table"],
    ),
    (
        "cl-on-table-vehicle",
        "[vehicle]\npreset = 'capsule'\ncl = 0.3\n[entry]\nspeed_mps = 11000.0\nfpa_deg = -6.5\n",
        "vehicle.cl",
        0.3,
        ["no `cl` for preset 'capsule'"],
    ),
    (
        "aero-table-alpha-not-increasing",
        "[vehicle]\npreset = 'custom'\nmass_kg = 1.0\narea_m2 = 1.0\n"
        "aero_table = [[10.0, 0.1, 1.0], [0.0, 0.2, 1.0]]\n" + ENTRY,
        "vehicle.aero_table",
        [[10.0, 0.1, 1.0], [0.0, 0.2, 1.0]],
        ["alpha increasing"],
    ),
    (
        "aero-table-cd-zero",
        "[vehicle]\npreset = 'custom'\nmass_kg = 1.0\narea_m2 = 1.0\n"
        "aero_table = [[0.0, 0.1, 0.0], [10.0, 0.2, 1.0]]\n" + ENTRY,
        "vehicle.aero_table",
        [[0.0, 0.1, 0.0], [10.0, 0.2, 1.0]],
        ["cd > 0"],
    ),
    (
        "alpha-min-above-max",
        "[vehicle]\nalpha_min_deg = 50.0\nalpha_max_deg = 40.0\n" + ENTRY,
        "vehicle.alpha_min_deg",
        50.0,
        ["≤ vehicle.alpha_max_deg (40)"],
    ),
    # --- control outside the vehicle's range
    (
        "alpha-below-glider-range",
        "[control]\nalpha_deg = 5.0\n" + ENTRY,
        "control.alpha_deg",
        5.0,
        ["from 10 to 90", "'etkin-glider'"],
    ),
    (
        "alpha-above-capsule-range",
        "[vehicle]\npreset = 'capsule'\n[control]\nalpha_deg = 40.0\n"
        "[entry]\nspeed_mps = 11000.0\nfpa_deg = -6.5\n",
        "control.alpha_deg",
        40.0,
        ["from 0 to 30", "'capsule'"],
    ),
    (
        "alpha-outside-narrowed-range",
        "[vehicle]\nalpha_max_deg = 60.0\n[control]\nalpha_deg = 63.0\n" + ENTRY,
        "control.alpha_deg",
        63.0,
        ["from 10 to 60"],
    ),
    (
        "bank-beyond-limit",
        "[control]\nbank_deg = 170.0\n" + ENTRY,
        "control.bank_deg",
        170.0,
        ["from -80 to 80", "'etkin-glider'"],
    ),
    # --- an entry that never reaches the atmosphere
    (
        "deorbit-burn-too-small",
        ORBIT + "[deorbit]\ndv_mps = 1.0\n",
        "deorbit.dv_mps",
        1.0,
        ["perigee below the entry interface", "never reaches the atmosphere"],
    ),
    (
        "deorbit-burn-cancelled-by-error",
        ORBIT + "[deorbit]\ndv_mps = 120.0\ndv_error_mps = -119.0\n",
        "deorbit.dv_mps",
        120.0,
        ["never reaches the atmosphere", "deorbit.dv_error_mps = -119.0"],
    ),
    (
        "fpa-zero-at-interface",
        "[entry]\nspeed_mps = 7900.0\nfpa_deg = 0.0\n",
        "entry.fpa_deg",
        0.0,
        ["a number < 0 at the entry interface", "never reaches the atmosphere"],
    ),
    (
        "fpa-positive-at-interface",
        "[entry]\nspeed_mps = 7900.0\nfpa_deg = 5.0\n",
        "entry.fpa_deg",
        5.0,
        ["a number < 0 at the entry interface", "never reaches the atmosphere"],
    ),
    (
        "fpa-positive-slow-at-interface",
        "[entry]\nspeed_mps = 5000.0\nfpa_deg = 1.0\n",
        "entry.fpa_deg",
        1.0,
        ["a number < 0 at the entry interface"],
    ),
    (
        "fpa-positive-rotating-mars",
        "[planet]\nname = 'mars'\n[entry]\nspeed_mps = 3400.0\nfpa_deg = 2.0\n",
        "entry.fpa_deg",
        2.0,
        ["a number < 0 at the entry interface"],
    ),
    (
        "perigee-above-interface",
        "[entry]\nspeed_mps = 7800.0\nfpa_deg = -0.1\naltitude_m = 250000.0\n",
        "entry.fpa_deg",
        -0.1,
        ["an entry that reaches the atmosphere", "vacuum perigee"],
    ),
    (
        "hyperbolic-outbound",
        "[entry]\nspeed_mps = 12000.0\nfpa_deg = 10.0\naltitude_m = 200000.0\n",
        "entry.fpa_deg",
        10.0,
        ["an entry that reaches the atmosphere"],
    ),
]


# What the model cannot hold, each refused with the reason (simnode/scenario.py's bounds).
CUSTOM = "[vehicle]\npreset = 'custom'\narea_m2 = 1.0\ncd = 1.0\n"
STILL = "[planet]\nrotating = false\n"
BEYOND_THE_MODEL = [
    (
        "speed-beyond-3-escape",
        "[entry]\nspeed_mps = 1e9\nfpa_deg = -6.0\n",
        "entry.speed_mps",
        1e9,
        [
            "at most 3 × the planet's escape speed (33.6 km/s for earth)",
            "returns from orbit, the Moon and the planets",
        ],
    ),
    (
        "speed-beyond-3-escape-mars",
        "[planet]\nname = 'mars'\n[entry]\nspeed_mps = 16000.0\nfpa_deg = -6.0\n",
        "entry.speed_mps",
        16000.0,
        ["(15.1 km/s for mars)"],
    ),
    (
        "burn-beyond-3-escape",
        ORBIT + "[deorbit]\ndv_mps = 1e6\n",
        "deorbit.dv_mps",
        1e6,
        [
            "a burn after which the entry speed is at most 3 × the planet's escape speed",
            "(this one: 992.3 km/s)",
        ],
    ),
    (
        "start-beyond-100-radii",
        "[entry]\nspeed_mps = 7000.0\nfpa_deg = -30.0\naltitude_m = 1e12\n",
        "entry.altitude_m",
        1e12,
        ["at most 100 planet radii (637,100 km for earth)", "the Sun's pull"],
    ),
    (
        "orbit-beyond-100-radii",
        "[orbit]\naltitude_m = 1e10\n" + DEORBIT,
        "orbit.altitude_m",
        1e10,
        ["at most 100 planet radii"],
    ),
    (
        "coast-longer-than-t-max",
        STILL + "[entry]\nspeed_mps = 500.0\nfpa_deg = -90.0\naltitude_m = 3e8\n",
        "entry.altitude_m",
        3e8,
        [
            "coast down to the entry interface (121.9 km) ends within sim.t_max_s (14400 s)",
            "this one takes 58.9 h in vacuum",
        ],
    ),
    (
        "coast-never-without-gravity",
        "[planet]\ngravity = 'none'\nrotating = false\n"
        "[entry]\nspeed_mps = 500.0\nfpa_deg = 10.0\naltitude_m = 3e5\n",
        "entry.altitude_m",
        3e5,
        ["never comes down to it (gravity 'none': a straight line)"],
    ),
    (
        "planet-radius-beyond-float64",
        "[planet]\nradius_m = 1e15\n" + ENTRY,
        "planet.radius_m",
        1e15,
        ["a radius of at most 1e+12 m", "float64"],
    ),
    (
        "planet-escape-near-light",
        "[planet]\nmu_m3ps2 = 1e25\n" + ENTRY,
        "planet.mu_m3ps2",
        1e25,
        ["at most 1 % of the speed of light", "Newtonian"],
    ),
    (
        "planet-surface-orbit-too-short",
        "[planet]\nradius_m = 1000.0\n" + ENTRY,
        "planet.radius_m",
        1000.0,
        [
            "surface orbit period 2π√(R³/μ) is at least 100 s",
            "this one's: 0.00995 s",
            "fixed steps",
        ],
    ),
    (
        "atmosphere-denser-than-water",
        "[planet]\natmosphere = 'exponential'\nrho0_kgpm3 = 1e6\nscale_height_m = 7000.0\n" + ENTRY,
        "planet.rho0_kgpm3",
        1e6,
        ["at most 1000 kg/m³", "no gas"],
    ),
    (
        "atmosphere-scale-height-under-a-km",
        "[planet]\natmosphere = 'exponential'\nrho0_kgpm3 = 1.2\nscale_height_m = 10.0\n" + ENTRY,
        "planet.scale_height_m",
        10.0,
        ["at least 1000 m", "fixed step"],
    ),
    (
        "ballistic-coefficient-at-the-end",
        CUSTOM + "mass_kg = 1e-6\n" + ENTRY,
        "vehicle.mass_kg",
        1e-6,
        [
            "a ballistic coefficient m/(CD S) of at least 4.33e-06 kg/m²",
            "at 30,480 m, falling at its terminal speed",
            "sim.dt_max_s = 0.01 s",
            "stability limit of the model's RK4",
        ],
    ),
    (
        "ballistic-coefficient-at-the-start",
        CUSTOM
        + "mass_kg = 1e-3\n[entry]\nspeed_mps = 100.0\nfpa_deg = -90.0\naltitude_m = 31000.0\n",
        "vehicle.mass_kg",
        1e-3,
        ["at least 0.00567 kg/m²", "at the start (31,000 m, 100 m/s)"],
    ),
    (
        "ballistic-coefficient-with-a-long-step",
        "[vehicle]\npreset = 'custom'\nmass_kg = 2.0\narea_m2 = 1.0\ncd = 1.0\n"
        "[end]\naltitude_m = 0.0\n[sim]\ndt_max_s = 1.0\nrate_hz = 1.0\n" + ENTRY,
        "vehicle.mass_kg",
        2.0,
        ["at least 3.1 kg/m²", "at 0 m", "sim.dt_max_s = 1 s"],
    ),
    (
        "sharp-nose",
        "[vehicle]\nnose_radius_m = 1e-9\n" + ENTRY,
        "vehicle.nose_radius_m",
        1e-9,
        ["a nose radius of at least 0.001 m", "Sutton–Graves"],
    ),
    (
        "aero-table-alpha-beyond-180",
        CUSTOM.replace("cd = 1.0\n", "") + "mass_kg = 1000.0\n"
        "aero_table = [[-400.0, 0.0, 1.0], [10.0, 0.1, 1.0]]\n" + ENTRY,
        "vehicle.aero_table",
        [[-400.0, 0.0, 1.0], [10.0, 0.1, 1.0]],
        ["from -180 to 180"],
    ),
    (
        "deorbit-error-reverses-the-burn",
        ORBIT + "[deorbit]\ndv_mps = 120.0\ndv_error_mps = -200.0\n",
        "deorbit.dv_error_mps",
        -200.0,
        ["deorbit.dv_mps + dv_error_mps > 0", "(this one: -80 m/s)"],
    ),
    (
        "deorbit-pitch-error-beyond-90",
        ORBIT + "[deorbit]\ndv_mps = 120.0\npitch_deg = 60.0\npitch_error_deg = 50.0\n",
        "deorbit.pitch_error_deg",
        50.0,
        ["within ±90°", "(this one: 110°)"],
    ),
    (
        "alpha-bank-steering-without-alpha-range",
        "[vehicle]\npreset = 'ballistic'\nsteering = 'alpha_bank'\n" + ENTRY,
        "vehicle.steering",
        "alpha_bank",
        ["'bank_only' for an α range of one value (0°)"],
    ),
    (
        "unknown-steering",
        "[vehicle]\nsteering = 'alpha_only'\n" + ENTRY,
        "vehicle.steering",
        "alpha_only",
        ["one of", "'bank_only'", "'alpha_bank'"],
    ),
]
BROKEN += BEYOND_THE_MODEL


@pytest.mark.parametrize(
    "text,key,value,allowed", [b[1:] for b in BROKEN], ids=[b[0] for b in BROKEN]
)
def test_broken_file_is_refused_with_one_message(tmp_path, text, key, value, allowed):
    _, msg = refused(tmp_path, text)
    assert f"`{key}`" in msg, f"key {key!r} not named: {msg}"
    if value is not NO_VALUE:
        assert repr(value) in msg, f"value {value!r} not shown: {msg}"
    for words in allowed:
        assert words in msg, f"{words!r} (what is allowed) missing: {msg}"


def test_toml_syntax_error(tmp_path):
    _, msg = refused(tmp_path, "[entry\nspeed_mps = 7900.0\n")
    assert "not valid TOML" in msg and "line 1" in msg


def test_toml_duplicate_key(tmp_path):
    _, msg = refused(tmp_path, "[entry]\nspeed_mps = 1.0\nspeed_mps = 2.0\nfpa_deg = -3.0\n")
    assert "not valid TOML" in msg and "line 3" in msg


@pytest.mark.parametrize(
    "text,missing",
    [
        ("", "[entry]"),
        ("[meta]\nname = 'x'\n", "[entry]"),
        (ORBIT, "[deorbit]"),
        (DEORBIT, "[orbit]"),
    ],
    ids=["empty", "no-start", "orbit-without-deorbit", "deorbit-without-orbit"],
)
def test_missing_start_table(tmp_path, text, missing):
    _, msg = refused(tmp_path, text)
    assert f"missing table `{missing}`" in msg
    assert "[entry] with speed_mps and fpa_deg, or [orbit] with [deorbit]" in msg


def test_no_such_file_lists_the_presets(tmp_path):
    p = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError) as ei:
        load(p)
    msg = str(ei.value)
    assert str(p) in msg and "no such file" in msg
    for name in preset_names():
        assert name in msg


def test_unreadable_file(tmp_path):
    d = tmp_path / "adir.toml"
    d.mkdir()
    with pytest.raises(ScenarioError, match="cannot read"):
        load(d)
    p = tmp_path / "latin1.toml"
    p.write_bytes(b"[meta]\nname = '\xe9'\n")
    with pytest.raises(ScenarioError) as ei:
        load(p)
    assert str(p) in str(ei.value) and "cannot read" in str(ei.value)


# ---------------------------------------------------------------------------
def test_there_are_presets():
    names = preset_names()
    assert "etkin-glider-earth" in names and "earth-deorbit-glider" in names
    assert names == sorted(names)


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_loads_by_name(name):
    sc = load(name)
    assert isinstance(sc, Scenario)
    assert sc.spec.meta.name == name
    assert sc.spec.meta.description
    assert sc.start.fpa_deg < 0.0
    assert sc.model.vehicle.alpha_min_deg <= sc.alpha_deg <= sc.model.vehicle.alpha_max_deg
    assert sc.substeps >= 1 and abs(sc.dt_s * sc.substeps * sc.rate_hz - 1.0) < 1e-12


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_loads_as_a_copied_file(tmp_path, name):
    text = resources.files("simnode.scenarios").joinpath(f"{name}.toml").read_text()
    p = write(tmp_path, text, f"{name}.toml")
    by_file, by_name = load(p), load(name)
    assert by_file.path == str(p)
    assert by_file.to_dict() == by_name.to_dict()
    assert by_file.start == by_name.start


def test_file_overrides_vehicle_preset_values(tmp_path):
    capsule = VEHICLES["capsule"]
    p = write(
        tmp_path,
        "[vehicle]\npreset = 'capsule'\nmass_kg = 9000.0\nalpha_max_deg = 25.0\n"
        "[entry]\nspeed_mps = 11000.0\nfpa_deg = -6.5\n",
        "heavy.toml",
    )
    v = load(p).model.vehicle
    assert v.mass_kg == 9000.0 and v.alpha_max_deg == 25.0
    # everything the file leaves out comes from the preset
    assert v.area_m2 == capsule.area_m2 and v.aero_table == capsule.aero_table
    assert v.nose_radius_m == capsule.nose_radius_m and v.alpha_min_deg == capsule.alpha_min_deg
    assert VEHICLES["capsule"].mass_kg == 5560.0  # the preset itself is untouched


def test_copied_preset_with_a_changed_value(tmp_path):
    text = resources.files("simnode.scenarios").joinpath("etkin-glider-earth.toml").read_text()
    text = text.replace('preset = "etkin-glider"\n', 'preset = "etkin-glider"\nmass_kg = 5000.0\n')
    text = text.replace("fpa_deg = -3.0", "fpa_deg = -2.0")
    sc, ref = load(write(tmp_path, text, "mine.toml")), load("etkin-glider-earth")
    assert sc.model.vehicle.mass_kg == 5000.0 and ref.model.vehicle.mass_kg != 5000.0
    assert sc.start.fpa_deg == -2.0
    assert sc.model.vehicle.area_m2 == ref.model.vehicle.area_m2
    assert sc.alpha_deg == ref.alpha_deg == 63.0
    assert sc.destination == ref.destination


def test_minimal_file_gets_defaults(tmp_path):
    sc = load(write(tmp_path, "[entry]\nspeed_mps = 7900\nfpa_deg = -3\n", "min.toml"))
    assert sc.name == "min"
    assert sc.model.vehicle.name == "etkin-glider"
    assert sc.start.alt_m == sc.model.ei_alt_m  # starts at the entry interface
    assert sc.start.speed_mps == 7900.0 and sc.start.heading_deg == 90.0
    assert sc.alpha_deg == VEHICLES["etkin-glider"].default_alpha_deg
    assert sc.destination is None


def test_sub_circular_level_start_at_interface_is_accepted(tmp_path):
    # fpa = 0 below circular speed: the interface is the apogee, the path goes down
    sc = load(write(tmp_path, "[entry]\nspeed_mps = 7000.0\nfpa_deg = 0.0\n", "level.toml"))
    assert sc.start.fpa_deg == 0.0


def test_deorbit_start_is_at_the_interface(tmp_path):
    sc = load("earth-deorbit-glider")
    assert abs(sc.start.alt_m - sc.model.ei_alt_m) < 1.0
    assert sc.start.fpa_deg < 0.0


# ---------------------------------------------------------------------------
def _cli(*args):
    return subprocess.run([BIN, *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(
    "text,key",
    [
        ("[entry]\nspeed_mps = 'fast'\nfpa_deg = -3.0\n", "entry.speed_mps"),
        ("[entry]\nspeed_mps = 7900.0\nfpa_deg = 5.0\n", "entry.fpa_deg"),
    ],
    ids=["wrong-type", "never-reaches-atmosphere"],
)
def test_cli_refuses_broken_scenario(tmp_path, text, key):
    p = write(tmp_path, text, "BROKEN.toml")
    r = _cli("trajectory", str(p))
    assert r.returncode == 2, r
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("reentry: ") and str(p) in lines[0] and f"`{key}`" in lines[0]
    assert r.stdout == ""


@pytest.mark.parametrize(
    "text,key,value", [b[1:4] for b in BEYOND_THE_MODEL], ids=[b[0] for b in BEYOND_THE_MODEL]
)
def test_cli_refuses_what_the_model_cannot_hold(tmp_path, text, key, value):
    """`reentry trajectory FILE`: exit 2, one line on stderr naming the file, the key
    and the value, no traceback, nothing flown."""
    p = write(tmp_path, text, "BEYOND.toml")
    r = _cli("trajectory", str(p))
    assert r.returncode == 2, r
    assert "Traceback" not in r.stderr and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"reentry: {p}: key `{key}` = {value!r} is not allowed; expected ")


TITAN = (
    "[planet]\nradius_m = 2574700.0\nmu_m3ps2 = 8.978e12\natmosphere = 'exponential'\n"
    "rho0_kgpm3 = 5.4\nscale_height_m = 40000.0\nentry_interface_m = 1270000.0\n"
    "[vehicle]\npreset = 'capsule'\n[entry]\nspeed_mps = 6000.0\nfpa_deg = -65.0\n"
)
BALLUTE = (
    "[vehicle]\npreset = 'custom'\nmass_kg = 30.0\narea_m2 = 10.0\ncd = 1.5\n"
    "[end]\naltitude_m = 0.0\n" + ENTRY
)


# (id, a scenario the model holds, the same beyond a bound, the key refused)
HELD_AND_BEYOND = [
    (
        "jupiter-60-kms",  # the Galileo probe entered at 47 km/s
        "[planet]\nname = 'jupiter'\n[vehicle]\npreset = 'capsule'\n"
        "[entry]\nspeed_mps = 60000.0\nfpa_deg = -8.0\n",
        ("60000.0", "200000.0"),
        "entry.speed_mps",
    ),
    (
        "earth-33-kms-plunge",
        "[vehicle]\npreset = 'ballistic'\n[entry]\nspeed_mps = 33000.0\nfpa_deg = -90.0\n",
        ("33000.0", "34000.0"),
        "entry.speed_mps",
    ),
    (
        "start-30000-km-up",
        STILL + "[entry]\nspeed_mps = 500.0\nfpa_deg = -90.0\naltitude_m = 3e7\n",
        ("3e7", "3e8"),
        "entry.altitude_m",
    ),
    (
        "deorbit-from-geo",
        "[orbit]\naltitude_m = 3.5786e7\n[deorbit]\ndv_mps = 1500.0\n",
        ("3.5786e7", "3.5786e9"),
        "orbit.altitude_m",
    ),
    (
        "titan-by-overrides",
        TITAN,
        ("scale_height_m = 40000.0", "scale_height_m = 400.0"),
        "planet.scale_height_m",
    ),
    ("titan-mass", TITAN, ("8.978e12", "8.978e22"), "planet.mu_m3ps2"),
    ("ballute-to-the-ground", BALLUTE, ("mass_kg = 30.0", "mass_kg = 3e-4"), "vehicle.mass_kg"),
    (
        "2-mm-leading-edge",
        "[vehicle]\nnose_radius_m = 0.002\n" + ENTRY,
        ("0.002", "0.0002"),
        "vehicle.nose_radius_m",
    ),
]


@pytest.mark.parametrize(
    "held,change,key", [h[1:] for h in HELD_AND_BEYOND], ids=[h[0] for h in HELD_AND_BEYOND]
)
def test_the_bounds_refuse_only_what_the_model_cannot_hold(tmp_path, held, change, key):
    """Planetary returns, a vertical plunge at 3 × escape speed, a start far out, a burn
    from GEO, Titan by overrides, a light ballute flown to the ground, a 2 mm leading
    edge: all load; the same one step beyond the bound is refused by that key."""
    sc = load(write(tmp_path, held, "held.toml"))
    assert sc.start.speed_mps > 0.0
    beyond = held.replace(*change)
    assert beyond != held
    _, msg = refused(tmp_path, beyond)
    assert f"`{key}`" in msg, msg


def test_cli_refuses_broken_profile_before_flying(tmp_path):
    prof = tmp_path / "BROKEN.csv"
    prof.write_text("t_s,alpha_deg,bank_deg\n0,40,0\n10,abc,0\n")
    r = _cli("trajectory", "etkin-glider-earth", "--profile", str(prof))
    assert r.returncode == 2, r
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(prof) in lines[0] and "row 2" in lines[0], r.stderr
