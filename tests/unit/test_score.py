"""The flight scores (flightlog/score.py) of a log written with the recorder's own writer
(McapLog) and read back: two flights split at a reset, each scored against values this
test computes itself from the profiles it wrote (loops over the samples, not numpy)."""

from __future__ import annotations

import math

import pytest

from contract import messages as M
from flightlog.logtool import load
from flightlog.recorder import McapLog
from flightlog.score import Segment, bank_reversals, score, segments
from pilot_console.display import Limits

EPOCH = 1_700_000_000_000_000_000
DT_S = 0.5
LIMITS = Limits(load_g=10.0, heat_wpm2=2e6, temp_k=2500.0)


def state(step, t_s, *, load_g, bank_deg, heat=1e5, temp=1500.0, pid="pilot-1", **kw):
    d = dict(
        step=step,
        t_ns=round(t_s * 1e9),
        lat_deg=0.0,
        lon_deg=0.01 * step,
        alt_m=80_000.0 - 100.0 * step,
        speed_mps=7_000.0 - 5.0 * step,
        fpa_deg=-1.0,
        heading_deg=90.0,
        alpha_deg=40.0,
        bank_deg=bank_deg,
        alpha_cmd_deg=40.0,
        bank_cmd_deg=bank_deg,
        load_g=load_g,
        heat_rate_wpm2=heat,
        rad_eq_temp_k=temp,
        heatsink_temp_k=300.0 + step,
        heat_load_jpm2=1e5 * step,
        density_kgpm3=1e-4,
        dyn_pressure_pa=1e3,
        range_m=1e3 * step,
        range_to_go_m=5e5 - 1e3 * step,
        phase="entry",
        drag_body_attached=False,
        control_seq=step,
        control_pilot_id=pid if step else "",
    )
    d.update(kw)
    return M.make(M.SimState, **d)


def event(step, t_s, name, value=0.0, detail=""):
    return M.make(
        M.SimEvent, step=step, t_ns=round(t_s * 1e9), event=name, value=value, detail=detail
    )


# flight 1: a load that rises through 9 g to 11 g and back; σ +30, through 0, −30, +2
# (inside the dead band: no sign), +40: two reversals. Then a reset.
LOADS_1 = [2.0, 5.0, 8.9, 9.0, 10.5, 11.0, 9.5, 4.0, 3.0]
BANKS_1 = [30.0, 30.0, 0.0, -30.0, -30.0, 2.0, 40.0, 40.0, 40.0]
# flight 2: the autopilot takes over at step 3 (named by the states' control), lands
LOADS_2 = [1.0, 3.0, 6.0, 7.0, 6.5]
BANKS_2 = [-20.0, -20.0, -20.0, -25.0, -25.0]
HEAT_2 = [1e5, 1.9e6, 2.1e6, 1.0e6, 1e5]


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("score") / "two.mcap")
    w = McapLog(path, "unit")

    def put(topic, msg):
        w.add(topic, EPOCH + msg.t_ns, EPOCH + msg.t_ns, M.encode(msg))

    put("sim/event", event(0, 0.0, "authority", detail="pilot-1"))
    for k, (g, b) in enumerate(zip(LOADS_1, BANKS_1)):
        put("sim/state", state(k, k * DT_S, load_g=g, bank_deg=b))
        if k == 4:
            put("sim/event", event(k, k * DT_S, "load_limit_start", 10.0))
    for k, (g, b, q) in enumerate(zip(LOADS_2, BANKS_2, HEAT_2)):
        if k == 1:  # as the sim sends it: after the fresh flight's first state, its step 1
            put("sim/event", event(1, DT_S, "reset"))
        pid = "autopilot" if k >= 3 else "pilot-1"
        ended = k == len(LOADS_2) - 1
        put(
            "sim/state",
            state(
                k,
                k * DT_S,
                load_g=g,
                bank_deg=b,
                heat=q,
                pid=pid,
                phase="ended" if ended else "entry",
            ),
        )
    put("sim/event", event(4, 4 * DT_S, "end_of_entry", 300.0))
    w.close()
    return path


def near_over(loads, limit):
    """Sim time near (≥ 90 %) and over the limit: an interval counts by its end value."""
    near = over = 0.0
    for v in loads[1:]:
        near += DT_S if v >= 0.9 * limit else 0.0
        over += DT_S if v > limit else 0.0
    return near, over


def test_the_log_splits_at_the_reset(log):
    segs = segments(load(log))
    assert [len(s.states) for s in segs] == [len(LOADS_1), len(LOADS_2)]
    assert segs[0].ended_by_reset and not segs[1].ended_by_reset
    assert [e.event for e in segs[0].events] == ["authority", "load_limit_start"]
    assert [e.event for e in segs[1].events] == ["reset", "end_of_entry"]


def test_each_flight_scores_what_its_states_hold(log):
    s1, s2 = (score(s, LIMITS) for s in segments(load(log)))
    assert s1.outcome == "reset" and s2.outcome == "landed"
    assert s1.load.peak == 11.0 and s1.load.t_peak_s == 5 * DT_S
    # near: 8.9 is under 9.0, 9.0 counts; over: 10.5 and 11.0
    assert (s1.load.near_s, s1.load.over_s) == near_over(LOADS_1, 10.0) == (2.0, 1.0)
    assert s1.load.peak_share == pytest.approx(1.1)
    assert s1.bank_reversals == 2
    assert s1.heat_rate.near_s == 0.0 and s1.heat_rate.peak == 1e5
    assert s1.time_of_flight_s == (len(LOADS_1) - 1) * DT_S
    assert s1.miss_m == 5e5 - 1e3 * (len(LOADS_1) - 1)
    assert s1.heat_load_jpm2 == 1e5 * (len(LOADS_1) - 1)

    assert s2.load.over_s == 0.0 and s2.load.peak == 7.0
    assert (s2.heat_rate.near_s, s2.heat_rate.over_s) == near_over(HEAT_2, 2e6) == (1.0, 0.5)
    assert s2.heat_rate.peak == 2.1e6 and s2.heat_rate.t_peak_s == 2 * DT_S
    assert s2.bank_reversals == 0
    assert s2.peak_heatsink_temp_k == 300.0 + len(LOADS_2) - 1
    # who flew: the intervals to states 1-2 under pilot-1's controls, 3-4 the autopilot's
    assert s2.flown_by_s == {"pilot-1": 2 * DT_S, "autopilot": 2 * DT_S}


def test_a_reset_event_before_the_fresh_flight_splits_there(tmp_path):
    path = str(tmp_path / "before.mcap")
    w = McapLog(path, "unit")
    for st in (state(j, j * DT_S, load_g=1.0, bank_deg=10.0) for j in (0, 1, 2)):
        w.add("sim/state", EPOCH + st.t_ns, EPOCH + st.t_ns, M.encode(st))
    ev = event(0, 0.0, "reset")
    w.add("sim/event", EPOCH + 3, EPOCH + 3, M.encode(ev))
    for j in (0, 1):
        st = state(j, j * DT_S, load_g=1.0, bank_deg=10.0)
        w.add("sim/state", EPOCH + 4 + j, EPOCH + 4 + j, M.encode(st))
    w.close()
    segs = segments(load(path))
    assert [len(s.states) for s in segs] == [3, 2]
    assert [e.event for e in segs[1].events] == ["reset"]


def test_a_reset_whose_event_was_lost_still_splits(tmp_path):
    path = str(tmp_path / "noevent.mcap")
    w = McapLog(path, "unit")
    for k in (0, 1, 2, 0, 1):
        st = state(k, k * DT_S, load_g=1.0, bank_deg=10.0)
        w.add("sim/state", EPOCH + st.t_ns, EPOCH + st.t_ns, M.encode(st))
    w.close()
    segs = segments(load(path))
    assert [len(s.states) for s in segs] == [3, 2]
    assert score(segs[0], LIMITS).outcome == "reset"
    assert score(segs[1], LIMITS).outcome == "flying"


@pytest.mark.parametrize(
    "banks,n",
    [
        ([30, -30, 30], 2),
        ([30, 4, -4, 30], 0),  # within the dead band: no sign, no reversal
        ([30, 0, -30, -30, 0, 30], 2),
        ([0, 0, 0], 0),
        ([-60, -10, 10, 60], 1),
    ],
)
def test_bank_reversals(banks, n):
    assert bank_reversals(banks) == n


def test_no_limit_means_no_time_near_it(log):
    s = score(segments(load(log))[1], Limits(load_g=10.0))
    assert s.heat_rate.limit is None and s.heat_rate.near_s == 0.0
    assert s.heat_rate.peak_share is None and math.isfinite(s.heat_rate.peak)


@pytest.mark.parametrize(
    "dest,along_m,cross_m",
    [
        ((0.0, 0.01), -1.0, 0.0),  # straight ahead: short
        ((0.0, -0.01), 1.0, 0.0),  # behind: long
        ((0.01, 0.0), 0.0, 1.0),  # north of an eastbound track: left of it, so the landing is right
        ((-0.01, 0.0), 0.0, -1.0),
    ],
)
def test_the_miss_in_parts_along_and_across_the_track(dest, along_m, cross_m):
    """The last state on the equator heading east; the destination 0.01° away: the
    miss's parts are ±R · 0.01° (a great circle's arc), the other part zero."""
    arc_m = 6.371e6 * math.radians(0.01)
    st = [state(0, 0.0, load_g=1.0, bank_deg=0.0, lon_deg=0.0, heading_deg=90.0)]
    seg = segments_of(st)
    s = score(seg, Limits(radius_m=6.371e6), destination=dest)
    assert s.miss_along_m == pytest.approx(along_m * arc_m, abs=1e-3)
    assert s.miss_cross_m == pytest.approx(cross_m * arc_m, abs=1e-3)
    assert score(seg, LIMITS).miss_along_m is None


def segments_of(states):
    return Segment(1, tuple(states), (), (), (), False)
