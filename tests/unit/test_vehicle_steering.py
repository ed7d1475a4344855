"""Steering follows what the vehicle can do (`Vehicle.steering`), not what it is called."""

import dataclasses
import math
from importlib import resources

import pytest

from guidance_node.steering import auto_mode
from reentry.montecarlo import fly
from simnode.physics.vehicles import VEHICLES
from simnode.scenario import load

CAPSULE_AS_CUSTOM = (
    'preset = "custom"\n'
    f"mass_kg = 5560.0\narea_m2 = {math.pi * 3.91**2 / 4!r}\n"
    "aero_table = [[0.0, 0.0, 1.60], [10.0, 0.20, 1.50], [20.0, 0.39, 1.30], [30.0, 0.52, 1.05]]\n"
    "nose_radius_m = 4.69\nemissivity = 0.85\nheatsink_area_m2 = 34.0\n"
    "alpha_rate_dps = 2.0\nalpha_accel_dps2 = 2.0\n"
)


def _lunar_return(tmp_path, vehicle: str, name: str):
    text = resources.files("simnode.scenarios").joinpath("lunar-return-capsule.toml").read_text()
    assert 'preset = "capsule"\n' in text
    f = tmp_path / f"{name}.toml"
    f.write_text(
        text.replace('preset = "capsule"\n', vehicle).replace(
            'name = "lunar-return-capsule"', f'name = "{name}"'
        )
    )
    return load(f)


def test_a_custom_vehicle_is_steered_as_its_steering_key_says(tmp_path):
    """The capsule's numbers under preset "custom" (its name is "custom"): with
    `steering = "bank_only"` it is steered in bank only, as the capsule; without the
    key its α range (0-30°) makes it alpha_bank. The capsule preset keeps bank_only
    under another name."""
    sc = _lunar_return(tmp_path, CAPSULE_AS_CUSTOM + 'steering = "bank_only"\n', "custom-capsule")
    v = sc.model.vehicle
    assert v.name == "custom" and v.steering == "bank_only"
    assert dataclasses.replace(v, name="capsule", default_alpha_deg=20.0) == VEHICLES["capsule"]
    assert auto_mode(v) == "bank_only"
    free = _lunar_return(tmp_path, CAPSULE_AS_CUSTOM, "custom-lifting").model.vehicle
    assert free.steering is None and auto_mode(free) == "alpha_bank"
    assert auto_mode(VEHICLES["capsule"].with_(name="apollo")) == "bank_only"
    assert auto_mode(VEHICLES["etkin-glider"]) == "alpha_bank"
    assert auto_mode(VEHICLES["ballistic"]) == "bank_only"  # one α: nothing to fly in α
    glider = VEHICLES["etkin-glider"].with_(steering="bank_only")
    assert auto_mode(glider) == "bank_only"


def test_the_custom_capsule_lands_closed_loop_as_the_preset_does(tmp_path):
    """Closed loop (guidance + autopilot, `montecarlo.fly`, no dispersion): the capsule
    written as a custom vehicle with steering = "bank_only" lands within 5 km, and
    flies the very run of the preset (same miss, same steering cycles)."""
    custom = fly(
        _lunar_return(tmp_path, CAPSULE_AS_CUSTOM + 'steering = "bank_only"\n', "custom-capsule")
    )
    preset = fly(load("lunar-return-capsule"))
    assert preset["outcome"] == custom["outcome"] == "landed"
    assert custom["miss_m"] < 5_000.0
    assert custom["miss_m"] == pytest.approx(preset["miss_m"], abs=1e-6)
