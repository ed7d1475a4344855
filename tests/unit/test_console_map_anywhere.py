"""The console's map over a pole and across the date line: the footprint of the start,
from guidance's own message, drawn in the vehicle's track frame, has its landings where
their great-circle distances put them (no wrap of longitude or latitude: the two track
coordinates and the distance close a right spherical triangle), the destination and the
current landing marked once each."""

import math
from importlib import resources

import pytest

from contract import messages as M
from guidance_node.guidance import Guidance
from pilot_console import display as D
from simnode.physics.frames import great_circle_m
from simnode.scenario import parse
from simnode.sim.simulation import Simulation


def _glider_at(lat_deg, lon_deg, heading_deg, dest):
    text = resources.files("simnode.scenarios").joinpath("etkin-glider-earth.toml").read_text()
    head, _, _ = text.partition("[entry]")
    text = (
        head + f"[entry]\nspeed_mps = 7600.0\nfpa_deg = -2.0\nheading_deg = {heading_deg}\n"
        f"lat_deg = {lat_deg}\nlon_deg = {lon_deg}\n\n[control]\nalpha_deg = 45.0\n\n"
        f"[destination]\nlat_deg = {dest[0]}\nlon_deg = {dest[1]}\n"
    )
    return parse(text, "anywhere.toml").with_rate(10.0)


@pytest.mark.parametrize(
    "lat,lon,heading",
    [
        (86.0, 120.0, 0.0),  # over the north pole
        (-10.0, 178.0, 90.0),  # east across the date line
        (-84.0, -179.0, 200.0),  # near the south pole, across the date line
    ],
)
def test_the_map_holds_anywhere_on_the_globe(lat, lon, heading):
    probe = _glider_at(lat, lon, heading, (0.0, 0.0))
    st = Simulation(probe).state_message()
    fp0 = Guidance(probe).footprint(st)
    ok = [i for i, f in enumerate(fp0.flags) if not f & (M.FLAG_SKIP | M.FLAG_NO_LANDING)]
    assert ok, "no valid landing"
    mid = ok[len(ok) // 2]
    dest = (fp0.landing_lat_deg[mid], fp0.landing_lon_deg[mid])
    sc = _glider_at(lat, lon, heading, dest)
    fp = Guidance(sc).footprint(st)
    R = sc.model.planet.radius_m
    to = D.track_frame(st.lat_deg, st.lon_deg, st.heading_deg, R)
    for i in ok:
        la, lo = fp.landing_lat_deg[i], fp.landing_lon_deg[i]
        along, cross = to(la, lo)
        gc_km = great_circle_m(st.lat_deg, st.lon_deg, la, lo, R) / 1000.0
        # along and across the track's great circle are the legs of a right spherical
        # triangle whose hypotenuse is the distance: cos d = cos a cos c, exactly
        k = R / 1000.0
        assert math.cos(gc_km / k) == pytest.approx(
            math.cos(along / k) * math.cos(cross / k), abs=1e-9
        )
        assert 0.0 < along < math.pi * R / 1000.0  # downrange, short of the antipode
    view = D.footprint_cells(fp, st, 60, 20, R)
    text = "\n".join(view.cells.plain())
    assert text.count("X") == 1 and text.count("+") == 1
