"""A campaign's rows on disk (reentry.runstore) and the open-loop rows (reentry.openloop):
the Parquet round trip gives the rows back exactly, parts are whole and never doubled,
an open-loop run lands where the sim flies the same trim, whatever the batch.
(The engine on real Dask workers: tests/system/test_campaign.py.)"""

import math

import pyarrow.dataset as pads
import pytest

from reentry import montecarlo as mc
from reentry import montecarlo_cli, openloop
from reentry.runstore import COLUMNS, RunStore, StoreError, flatten, table, unflatten
from simnode.scenario import load


@pytest.fixture(scope="module")
def rows():
    """Guided rows (the capsule, cheaply: 5 Hz, a command every 20 s), rows without a
    destination and open-loop ones."""
    cap = load("lunar-return-capsule").with_rate(5.0)
    utia = load("utia-transition").with_rate(5.0)
    d = mc.draw(3, 4)
    return (
        [mc.fly(cap, x, 20.0) for x in d[:2]]
        + [mc.fly(utia, d[2])]
        + openloop.fly_batch(load("etkin-glider-earth"), mc.draw(3, 4))
    )


def test_a_row_flattens_to_the_columns_and_back(rows):
    assert {r["outcome"] for r in rows} == {"landed"}
    for r in rows:
        flat = flatten(r)
        assert tuple(flat) == COLUMNS
        assert unflatten(flat) == r
    # a limit exceeded: its time over and longest interval, 0 when it was not
    over = {**rows[0], "limits_exceeded": {"load_g": {"limit": 10.0, "duration_s": 3.5,
                                                      "longest_s": 2.0}}}  # fmt: skip
    flat = flatten(over)
    assert (flat["load_over_s"], flat["load_over_longest_s"], flat["heat_rate_over_s"]) == (
        3.5,
        2.0,
        0.0,
    )
    assert unflatten(flat) == over


def test_parts_read_back_as_one_table(rows, tmp_path):
    store = RunStore(tmp_path / "c")
    store.create(resume=False)
    guided = [dict(r, run=i) for i, r in enumerate(rows[:2])]
    store.write_part(table(guided[1:]))
    store.write_part(table(guided[:1]))
    assert [p.name for p in store.parts()] == [
        "part-000000000-000001.parquet",
        "part-000000001-000001.parquet",
    ]
    assert store.rows() == guided  # in run order, whatever order the parts came in
    t = pads.dataset(store.runs_dir, format="parquet").to_table()
    assert t.num_rows == 2 and set(t.column_names) == set(COLUMNS)
    assert store.done_runs() == {0, 1}
    with pytest.raises(StoreError, match="give --resume"):
        store.create(resume=False)
    with pytest.raises(StoreError, match="exists already"):
        store.write_part(table([guided[1]]))
    store.write_part(table([dict(guided[0], run=5), dict(guided[1], run=1)]))  # doubles run 1
    with pytest.raises(StoreError, match="run 1 is in more than one part"):
        store.read()


def test_open_loop_lands_where_the_sim_flies_the_trim():
    """utia-transition has no destination: `montecarlo.fly` holds its trim through the
    dispersed world in the sim (0.02 s steps); the open-loop row flies the same at the
    2 s guidance step, within the predictor's 50 m (tests/validation/test_convergence.py)
    plus what its landing interpolation adds."""
    sc = load("utia-transition")
    d = mc.draw(4, 2)
    batch = openloop.fly_batch(sc, d)
    for d_i, ol in zip(d, batch):
        sim = mc.fly(sc, d_i)
        assert ol["outcome"] == sim["outcome"] == "landed"
        assert (
            math.hypot(
                ol["downrange_m"] - sim["downrange_m"], ol["crossrange_m"] - sim["crossrange_m"]
            )
            < 200.0
        )
        assert ol["peak_load_g"] == pytest.approx(sim["peak_load_g"], rel=0.02)
        assert ol["time_of_flight_s"] == pytest.approx(sim["time_of_flight_s"], abs=3.0)
    # one batch or several: the same rows
    split = openloop.fly_batch(sc, d[:1]) + openloop.fly_batch(sc, d[1:])
    strip = [{k: v for k, v in r.items() if k != "timing"} for r in batch]
    assert [{k: v for k, v in r.items() if k != "timing"} for r in split] == strip


def test_resume_needs_the_same_settings_and_may_grow(rows, tmp_path):
    """A resumed campaign: the settings that fix the rows must match; --runs may grow
    (run i depends on the seed and i only), not shrink below a run flown."""
    sc = load("lunar-return-capsule").with_rate(5.0)
    mine = montecarlo_cli.settings(sc, 6, 4, "wingrove", 20.0)
    store = RunStore(tmp_path / "c")
    store.create(resume=False)
    store.write_summary({"status": "interrupted", "settings": mine})
    store.write_part(table([dict(rows[0], run=5)]))
    assert montecarlo_cli._resumable(store, mine) is None
    assert montecarlo_cli._resumable(store, {**mine, "runs": 40}) is None
    assert "holds run 5 already" in montecarlo_cli._resumable(store, {**mine, "runs": 5})
    other = montecarlo_cli.settings(sc.with_rate(10.0), 6, 4, "predictor-corrector", 20.0)
    why = montecarlo_cli._resumable(store, other)
    assert why.startswith(f"--resume: {store.root} holds a campaign with other settings (")
    assert "mode 'wingrove'" in why and "rate_hz 5.0" in why
