"""The threaded batch (`reentry footprint --threads N`): the same footprint as one thread,
row for row; a bad thread count is one clear line."""

import subprocess

import numpy as np
import pytest

from guidance_node.footprint import footprint
from guidance_node.predictor import Predictor
from simnode.scenario import load
from tests.conftest import BIN


@pytest.mark.parametrize("preset", ["etkin-glider-earth", "lunar-return-capsule"])
def test_two_threads_fly_the_same_footprint(preset):
    sc = load(preset)
    one, two = footprint(Predictor(sc)), footprint(Predictor(sc, threads=2))
    for name in ("lat_deg", "lon_deg", "outcome", "peak_load_g", "time_to_go_s"):
        assert np.array_equal(getattr(one.grid, name), getattr(two.grid, name)), name
    assert np.array_equal(one.grid.X, two.grid.X) and np.array_equal(one.grid.K, two.grid.K)
    assert one.boundaries == two.boundaries and one.edge_trims == two.edge_trims


def test_a_bad_thread_count_is_one_line():
    r = subprocess.run(
        [BIN, "footprint", "etkin-glider-earth", "--threads", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--threads: '0': a whole number of threads, at least 1" in r.stderr
