"""The footprint of what the vehicle flies (`guidance_node.reach`), and its picture.

- its "inside" is guidance's recommendation reaching the destination, on the six
  presets at a few instants, the way the guidance node publishes both;
- a vehicle steered in bank only (the capsule) gets the reach of |σ| with reversals:
  one filled region that holds the destination its recommendation reaches;
- the picture labels every line that has a valid run, and no two labels overlap.
"""

import dataclasses
import subprocess

import numpy as np
import pytest

from guidance_node.footprint import TrackFrame, footprint, point_in_polygon
from guidance_node.guidance import Guidance
from guidance_node.picture import draw
from guidance_node.predictor import Predictor
from guidance_node.reach import vehicle_footprint
from simnode.scenario import load, preset_names
from simnode.sim.simulation import Simulation
from tests.conftest import BIN

FRACTIONS = (0.0, 0.25, 0.5)


def _states(sc):
    """States of the open-loop flight at the trim (10 Hz) at FRACTIONS of its entry, and
    its landing point."""
    sim = Simulation(sc)
    rows = []
    while not sim.done:
        st = sim.state_message()
        if st.phase == "entry":
            rows.append(st)
        sim.tick()
    landing = (sim.summary()["landing_lat_deg"], sim.summary()["landing_lon_deg"])
    return [rows[int(f * (len(rows) - 1))] for f in FRACTIONS], landing


@pytest.mark.parametrize("preset", sorted(preset_names()))
def test_inside_is_the_recommendation_reaching_the_destination(preset):
    """As the node answers a state: its footprint's `destination_inside` and its
    command's `reachable` are the same, at every instant tried; for the preset's own
    destination (if any), one 30 km off the open-loop landing, and one 75° of latitude
    away from it (8,300 km across: out of reach of every vehicle)."""
    sc = load(preset).with_rate(10.0)
    states, (lat, lon) = _states(sc)
    dests = [
        d
        for d in (sc.destination, (lat + 0.27, lon), (lat - 75.0 if lat > 0 else lat + 75.0, lon))
        if d
    ]
    for dest in dests:
        g = Guidance(dataclasses.replace(sc, destination=dest))
        for st in states:
            g.observe(st)
            fp, cmd = g.footprint(st), g.command(st)
            assert fp.destination_inside == cmd.reachable, (dest, st.t_ns * 1e-9, cmd.reason)
            if dest == dests[-1]:
                assert not cmd.reachable
    if preset == "lunar-return-capsule":  # its own destination, from the start
        g = Guidance(sc)
        g.observe(states[0])
        assert g.footprint(states[0]).destination_inside and g.command(states[0]).reachable


def test_the_capsule_footprint_is_the_reach_of_its_bank_with_reversals():
    """At the start: one α (its trim), σ of each sign to ±180°; one filled region
    holding the destination, which the recommendation reaches (with reversals: the
    constant bank itself lands 336 km right of it); the grid footprint over α it does
    not fly said 'inside' while its recommendation missed by 336 km."""
    sc = load("lunar-return-capsule")
    r = vehicle_footprint(Predictor(sc))
    fp, s = r.footprint, r.steering
    assert fp.bank_only and list(fp.alphas_deg) == [sc.alpha_deg]
    assert fp.banks_deg[0] == -180.0 and fp.banks_deg[-1] == 180.0
    assert len(fp.boundaries) == 1
    assert fp.destination_inside and s.reachable and s.predicted_miss_m < 100.0
    assert 300e3 < s.residual_m[1] < 370e3  # the constant bank's own landing, across
    pts = fp.plane.to(np.array(fp.boundary)[:, 0], np.array(fp.boundary)[:, 1])
    assert point_in_polygon(fp.plane.to(*sc.destination), pts)
    # the rungs join the two constant-bank lines at the same |σ|
    assert fp.contours_bank and all(len(c["lines"][0]) == 2 for c in fp.contours_bank)
    grid = footprint(Predictor(sc))  # α 0-30° × σ ±90°: the fingers of trims not flown
    assert len(grid.alphas_deg) > 1 and fp.trajectories < grid.trajectories + 79


def test_track_frame_point_inverts_coords():
    f = TrackFrame(10.0, 30.0, 57.0, 6.371e6)
    lat, lon = f.point(np.array([1e5, 2.5e6]), np.array([-2e4, 3e5]))
    a, c = f.coords(lat, lon)
    assert np.allclose(a, [1e5, 2.5e6], atol=1e-6) and np.allclose(c, [-2e4, 3e5], atol=1e-6)


@pytest.mark.parametrize("axes", ["track", "latlon"])
@pytest.mark.parametrize("preset", sorted(preset_names()))
def test_every_line_is_labelled_and_no_labels_overlap(preset, axes, tmp_path):
    """The picture of each preset's footprint: each constant-α and constant-σ line with a
    valid run carries its label, and no two label boxes overlap."""
    r = vehicle_footprint(Predictor(load(preset)))
    fp = r.footprint
    out = tmp_path / "fp.png"
    placed = draw(fp, r.steering, str(out), title=preset, axes=axes)
    assert out.stat().st_size > 10_000
    want = sum(1 for c in fp.contours_alpha + fp.contours_bank if c["lines"])
    assert len(placed) == want
    texts = [t for t, _ in placed]
    assert len(set(texts)) == len(texts) or fp.bank_only is False
    for i, (_, a) in enumerate(placed):
        for _, b in placed[i + 1 :]:
            assert not a.overlaps(b), (preset, axes)


def test_the_picture_axes_are_checked():
    r = subprocess.run(
        [BIN, "footprint", "etkin-glider-earth", "--png", "/dev/null", "--axes", "polar"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--axes" in r.stderr.strip().splitlines()[-1]


def _cells_by_loop(ok, edge_of, P_uv, P_trim, na, nb):
    """The cells' triangles, one cell at a time: the reference `_cell_triangles` holds to."""
    n, tris, trims = na * nb, [], []
    for i in range(na - 1):
        for j in range(nb - 1):
            c = [i * nb + j, i * nb + j + 1, (i + 1) * nb + j + 1, (i + 1) * nb + j]
            poly = []
            for q in range(4):
                a, b = c[q], c[(q + 1) % 4]
                if ok[a]:
                    poly.append(a)
                m = edge_of.get(frozenset((a, b)))
                if m is not None:
                    poly.append(n + m)
            for q in range(1, len(poly) - 1):
                t = [poly[0], poly[q], poly[q + 1]]
                tris.append(P_uv[t])
                trims.append(P_trim[t])
    return np.array(tris, float).reshape(-1, 3, 2), np.array(trims, float).reshape(-1, 3, 2)


def test_the_cells_triangles_are_the_marching_squares_of_each_cell_in_order():
    """On random grids and validity: the same triangles, in the same order (the
    steering's start search meets them in that order), as cell-by-cell marching squares."""
    from guidance_node.footprint import _cell_triangles

    rng = np.random.default_rng(1)
    for _ in range(50):
        na, nb = int(rng.integers(2, 10)), int(rng.integers(2, 14))
        ok = rng.random(na * nb) > rng.random()
        mixed = [
            (i * nb + j, i2 * nb + j2)
            for i in range(na)
            for j in range(nb)
            for i2, j2 in ((i, j + 1), (i + 1, j))
            if i2 < na and j2 < nb and ok[i * nb + j] != ok[i2 * nb + j2]
        ]
        edge_of = {frozenset(e): m for m, e in enumerate(mixed)}
        P, T = rng.random((na * nb + len(mixed), 2)), rng.random((na * nb + len(mixed), 2))
        a, b = _cell_triangles(ok, edge_of, P, T, na, nb)
        want_a, want_b = _cells_by_loop(ok, edge_of, P, T, na, nb)
        assert np.array_equal(a, want_a) and np.array_equal(b, want_b), (na, nb)
