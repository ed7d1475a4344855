"""The entry corridor, lecture Fig. 20: 'for a vehicle returning from a Moon
mission and using the purely ballistic entry technique ... of the order of
only 8 miles in width', 'greater than 100 miles' with high L/D and rolling
manoeuvres."""

import json
import subprocess

from guidance_node.corridor import corridor
from simnode.physics.constants import MILE_M
from simnode.scenario import parse
from tests.conftest import BIN

LUNAR = """
[planet]
name = "earth"
atmosphere = "us1976"
rotating = false
[vehicle]
preset = "{vehicle}"
{extra}
[entry]
speed_mps = 11000.0
fpa_deg = -6.0
"""


def _corridor(vehicle, extra="", alpha=None):
    return corridor(parse(LUNAR.format(vehicle=vehicle, extra=extra), f"{vehicle}.toml"), alpha)


def test_ballistic_lunar_return_corridor_is_about_8_miles():
    """Measured 8.0 mi (12.9 km) between skip-out at −5.78° and 10 g at −6.31°;
    'of the order of' 8 miles: we assert 5 to 12 miles."""
    c = _corridor("ballistic")
    assert c["exists"]
    assert -6.0 < c["overshoot_fpa_deg"] < -5.5 and -6.6 < c["undershoot_fpa_deg"] < -6.0
    assert 5.0 < c["width_perigee_m"] / MILE_M < 12.0


def test_lift_widens_the_corridor():
    """With lift the corridor widens several times: the L/D 0.3 capsule
    rolling to 180° (measured 33.6 mi, Apollo's was about 2°: here 2.2°), and
    the glider at L/D 1.5 rolling over (measured 60 mi; the lecture's
    'greater than 100 miles' needs lift modulated during the entry, not the
    constant trims this corridor is flown with)."""
    ballistic = _corridor("ballistic")["width_perigee_m"]
    cap = _corridor("capsule")
    assert 1.8 < cap["width_deg"] < 2.6
    assert cap["width_perigee_m"] > 3 * ballistic
    glider = _corridor("etkin-glider", "bank_max_deg = 180.0", alpha=31.0)
    assert glider["width_perigee_m"] > cap["width_perigee_m"]
    assert glider["width_perigee_m"] / MILE_M > 50.0


def test_corridor_command_json():
    r = subprocess.run(
        [BIN, "corridor", "lunar-return-capsule", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)
    assert c["exists"] and c["overshoot_fpa_deg"] > c["undershoot_fpa_deg"]
    # the preset's own −6.5° entry lies inside its corridor
    assert c["undershoot_fpa_deg"] < -6.5 < c["overshoot_fpa_deg"]
