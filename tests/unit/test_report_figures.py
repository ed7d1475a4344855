"""The report's pictures as a person judges them (flightlog/report_figures.py): every
numeric axis labelled with its unit, a title, a legend wherever there are several lines,
the limit lines labelled, the flights told apart by dash as well as colour (a grey
print); and the page (flightlog/report.py) of a log written with the recorder's writer:
one inline PNG per picture, the header, the scores' JSON."""

from __future__ import annotations

import json
import math
import os
import re

import pytest

from contract import messages as M
from flightlog import report_figures as rf
from flightlog.logtool import load
from flightlog.recorder import McapLog
from flightlog.report import debrief, page
from flightlog.score import score, segments
from pilot_console.display import Limits
from simnode.scenario import load as load_scenario
from tests.conftest import guidance_command

SCENARIO = "lunar-return-capsule"
EPOCH = 1_700_000_000_000_000_000
UNIT = re.compile(r"\(.+\)")


def state(k: int, pid: str) -> M.SimState:
    """A made-up descent: 120 km at 11 km/s down to 30 km at 2 km/s over 100 steps."""
    f = k / 100
    return M.make(
        M.SimState,
        step=k,
        t_ns=k * 2_000_000_000,
        lat_deg=0.0,
        lon_deg=0.2 * k,
        alt_m=120e3 - 90e3 * f,
        speed_mps=11e3 - 9e3 * f,
        fpa_deg=-5.0 + 3 * f,
        heading_deg=90.0,
        alpha_deg=20.0,
        bank_deg=60.0 if k < 50 else -60.0,
        alpha_cmd_deg=20.0,
        bank_cmd_deg=60.0 if k < 48 else -60.0,
        load_g=11.0 * math.sin(math.pi * f),
        heat_rate_wpm2=4.8e6 * math.sin(math.pi * f),
        rad_eq_temp_k=800 + 2500 * math.sin(math.pi * f),
        heatsink_temp_k=300.0 + k,
        heat_load_jpm2=1e6 * k,
        density_kgpm3=1e-4,
        dyn_pressure_pa=1e4,
        range_m=22e3 * k,
        range_to_go_m=2.2e6 - 22e3 * k,
        phase="ended" if k == 100 else "entry",
        drag_body_attached=False,
        control_seq=k,
        control_pilot_id=pid if k else "",
    )


def write_log(path, pid="pilot-1", handover_at=None, physics=None):
    sc = load_scenario(SCENARIO)
    w = McapLog(str(path), "unit")
    if physics is not None:
        w.metadata("versions", {"physics": physics})
    put = lambda topic, msg, t: w.add(topic, EPOCH + t, EPOCH + t, M.encode(msg))
    put("sim/scenario", sc.info(EPOCH), 0)
    for k in range(101):
        who = "autopilot" if handover_at is not None and k >= handover_at else pid
        st = state(k, who)
        put("sim/state", st, st.t_ns)
        if k == handover_at:
            ev = M.make(M.SimEvent, step=k, t_ns=st.t_ns, event="authority", detail="autopilot")
            put("sim/event", ev, st.t_ns)
        if k % 10 == 0:
            g = M.make(M.GuidanceCommand, **{**_guidance(k), "t_ns": st.t_ns})
            put("guidance/command", g, st.t_ns)
    w.close()


def _guidance(k):
    return {
        f: getattr(guidance_command(step=k, alpha_deg=20.0, bank_deg=55.0), f)
        for f in M.GuidanceCommand.__struct_fields__
        if f != "schema_version"
    }


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("figs")
    a, b = d / "person.mcap", d / "auto.mcap"
    write_log(a, handover_at=60)
    write_log(b, pid="autopilot", physics="0123456789abcdef")
    return str(a), str(b)


@pytest.fixture(scope="module")
def runs(logs):
    limits = Limits.of(load_scenario(SCENARIO))
    out = []
    for i, path in enumerate(logs):
        seg = segments(load(path))[0]
        out.append(rf.Run(path, seg, score(seg, limits), limits, i))
    return out


def figures(runs):
    sc = load_scenario(SCENARIO)
    dest = sc.info(EPOCH)
    return {
        "ground track": rf.ground_track(
            runs, (dest.destination_lat_deg, dest.destination_lon_deg), 6.371e6, "track"
        ),
        "time series": rf.time_series(runs, "series"),
        "corridor": rf.corridor(runs, sc.model, "corridor"),
        "attitude": rf.attitude(runs[0], "attitude"),
    }


def _number(text: str) -> bool:
    return re.fullmatch(r"[−\-]?[\d,.]+", text) is not None


def test_every_axis_says_what_and_in_what_unit(runs):
    for name, fig in figures(runs).items():
        fig.canvas.draw()  # the layout and the tick labels, as when saved
        titled = bool(fig._suptitle and fig._suptitle.get_text())
        for ax in fig.axes:
            titled |= bool(ax.get_title() or ax.get_title(loc="left"))
            xticks = [t.get_text() for t in ax.get_xticklabels() if t.get_visible()]
            yticks = [t.get_text() for t in ax.get_yticklabels() if t.get_visible()]
            if any(xticks):  # a shared axis is labelled once, under the lowest panel
                assert UNIT.search(ax.get_xlabel()), (name, ax.get_xlabel())
            if all(_number(t) for t in yticks if t):  # not the names of who flew
                assert UNIT.search(ax.get_ylabel()), (name, ax.get_ylabel())
        assert titled, name


def test_several_lines_have_a_legend_and_the_limits_are_labelled(runs):
    for name, fig in figures(runs).items():
        for ax in fig.axes:
            lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
            if len(lines) > 1:
                assert ax.get_legend() is not None or fig.legends, name
    series = figures(runs)["time series"]
    words = [t.get_text() for ax in series.axes for t in ax.texts]
    assert any("load limit 10 g" in w for w in words)
    assert any("heat-rate limit 500 W/cm²" in w for w in words)
    assert any("rad-eq at the heat-rate limit" in w for w in words)
    corridor = figures(runs)["corridor"]
    labels = [t.get_text() for t in corridor.axes[0].get_legend().get_texts()]
    assert sum("limit" in t for t in labels) == 2


def test_flights_are_told_apart_in_grey_by_their_dashes():
    dashes = [ls for _, ls in rf.STYLES]
    assert len({str(d) for d in dashes}) == len(dashes)
    colours = [c for c, _ in rf.STYLES]
    assert len(set(colours)) == len(colours)


def test_who_flew_follows_the_controls(runs):
    st = runs[0].segment.states
    t = [s.t_ns * 1e-9 for s in st]
    spans = rf.flown_spans(st, t)
    # the hand-over at step 60 (120 s): the interval to it is the last under pilot-1
    assert list(spans) == ["pilot-1", "autopilot"]
    assert spans["pilot-1"] == [(0.0, pytest.approx(118.0))]
    assert spans["autopilot"] == [(pytest.approx(118.0), pytest.approx(82.0))]
    assert runs[0].score.flown_by_s == pytest.approx({"pilot-1": 118.0, "autopilot": 82.0})


def test_the_page_holds_a_picture_each_and_the_scores(logs):
    text = page([debrief(p, i) for i, p in enumerate(logs)])
    imgs = re.findall(r'<img alt="([^"]+)" src="data:image/png;base64,', text)
    stems = [os.path.splitext(os.path.basename(p))[0] for p in logs]
    assert imgs == ["ground track", "time series", "altitude against speed"] + [
        f"attitude of {s}" for s in stems
    ]
    assert "http" not in text.replace("http-equiv", "")
    scores = json.loads(
        re.search(r'<script type="application/json" id="scores">(.*?)</script>', text).group(1)
    )
    assert [s["file"] for s in scores] == list(logs)
    assert scores[0]["load"]["over_s"] > 0 and scores[0]["bank_reversals"] == 1
    assert "pilot-1, autopilot" in text  # the header's pilots, in order
    # the second log says it was recorded with other physics; the first says nothing
    assert text.count("recorded with other physics (sources 0123456789abcdef") == 1
    assert text.count("This log is incomplete") == 0
