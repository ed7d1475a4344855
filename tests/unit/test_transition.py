"""The lecture's family of transition paths (simnode/physics/transition.py): a drag
body sized so that the path meets the equilibrium glide at the match point."""

import math

import numpy as np
import pytest

from reentry.figures.utia import FAMILY, family
from simnode.physics.integrate import fly_rows
from simnode.physics.layout import (
    K_ATTACHED,
    K_MATCH_ALT,
    K_MATCH_SPEED,
    K_MATCH_VR,
    K_T_JETTISON,
    P_DB_CDA,
)
from simnode.physics.transition import glide_fpa_rad
from simnode.scenario import ScenarioError, parse


def _match(sc, cd_area=None, dt=0.01):
    """(flight-path angle at M, the glide's there), degrees; the trackers."""
    P = np.tile(sc.model.params(), (1, 1))
    if cd_area is not None:
        P[0, P_DB_CDA] = cd_area
    _, _, K = fly_rows(sc.model, [sc.initial()], dt, params=P)
    k = K[0]
    cl, cd = (float(c[0]) for c in sc.model.vehicle.coefficients(sc.alpha_deg))
    fpa = math.degrees(math.asin(k[K_MATCH_VR] / k[K_MATCH_SPEED]))
    glide = math.degrees(glide_fpa_rad(sc.model, k[K_MATCH_ALT], k[K_MATCH_SPEED], cl / cd))
    return fpa, glide, k


@pytest.mark.parametrize("entry_deg", [2.0, 4.0, 6.0])
def test_the_sized_body_meets_the_glide_at_the_match_point(entry_deg):
    """At the sim's 0.01 s step the path's angle at M is the glide's to 1e-3 deg (the
    sizing flies 0.5 s steps; the match point is located inside the step: measured
    3e-5 deg at 3 and 5 deg); the body goes there, below the interface."""
    sc = family(entry_deg)
    fpa, glide, k = _match(sc)
    assert fpa == pytest.approx(glide, abs=1e-3)
    assert glide < 0.0  # descending, gently
    assert k[K_ATTACHED] == 0.0 and k[K_T_JETTISON] > 0.0
    assert 0.0 < k[K_MATCH_ALT] < sc.model.ei_alt_m


def test_a_lighter_body_climbs_at_the_match_a_heavier_one_dives():
    sc = family(4.0)
    cda = sc.model.vehicle.drag_body.cd_area_m2
    light, glide_l, _ = _match(sc, 0.5 * cda)
    heavy, glide_h, _ = _match(sc, 2.0 * cda)
    assert light > glide_l and heavy < glide_h


def test_steeper_entries_need_a_bigger_body():
    sizes = [family(a).model.vehicle.drag_body.cd_area_m2 for a in (2.0, 4.0, 6.0)]
    assert sizes == sorted(sizes) and sizes[0] > 0.0


def test_a_drag_body_without_its_size_is_one_line():
    text = FAMILY.format(fpa=-4.0).replace('jettison = "glide_match"', 'jettison = "command"')
    with pytest.raises(ScenarioError) as e:
        parse(text, "f.toml")
    msg = str(e.value)
    assert "\n" not in msg and "vehicle.drag_body.cd_area_m2" in msg and "glide_match" in msg


def test_no_glide_to_meet_is_one_line():
    """A body of no lift has no equilibrium glide: the scenario says so."""
    text = (
        FAMILY.format(fpa=-4.0)
        .replace('preset = "etkin-glider"', 'preset = "ballistic"')
        .replace("[control]\nalpha_deg = 31.0\n", "")
    )
    with pytest.raises(ScenarioError) as e:
        parse(text, "f.toml")
    msg = str(e.value)
    assert "\n" not in msg and "glide_match" in msg and "no lift" in msg, msg
