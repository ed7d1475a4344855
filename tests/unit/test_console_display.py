"""The console's drawing and warning logic, on hand-made messages (no textual, no bus)."""

import math

import pytest

from contract import messages as M
from pilot_console import display as D
from tests.conftest import guidance_command

R = 6.371e6
KM_PER_DEG = R * math.pi / 180 / 1000


def state(**kw):
    d = dict(
        step=10,
        t_ns=10 * 20_000_000,
        lat_deg=0.0,
        lon_deg=0.0,
        alt_m=70_000.0,
        speed_mps=7000.0,
        fpa_deg=-1.0,
        heading_deg=90.0,
        alpha_deg=45.0,
        bank_deg=10.0,
        alpha_cmd_deg=45.0,
        bank_cmd_deg=10.0,
        load_g=2.0,
        heat_rate_wpm2=1e6,
        rad_eq_temp_k=1500.0,
        heatsink_temp_k=400.0,
        heat_load_jpm2=1e7,
        density_kgpm3=1e-4,
        dyn_pressure_pa=2e3,
        range_m=1e6,
        range_to_go_m=2e6,
        phase="entry",
        drag_body_attached=False,
    )
    d.update(kw)
    return M.make(M.SimState, **d)


def footprint(dest=(0.5, 20.0), inside=True):
    """A 3 × 5 grid flying east from (0, 0): α sets the downrange (lon 25°, 20°, 15°),
    σ the crossrange (lat ±1°, ±0.5°, 0)."""
    alphas, banks = [30.0, 45.0, 60.0], [-40.0, -20.0, 0.0, 20.0, 40.0]
    lat, lon = [], []
    for ia in range(3):
        for ib in range(5):
            lat.append(banks[ib] / 40.0)
            lon.append(25.0 - 5.0 * ia)
    boundary = [(-1.0, 15.0), (-1.0, 25.0), (1.0, 25.0), (1.0, 15.0)]
    return M.make(
        M.GuidanceFootprint,
        step=0,
        t_ns=0,
        alphas_deg=alphas,
        banks_deg=banks,
        landing_lat_deg=lat,
        landing_lon_deg=lon,
        peak_load_g=[3.0] * 15,
        flags=[0] * 15,
        boundary=boundary,
        destination_lat_deg=dest[0],
        destination_lon_deg=dest[1],
        destination_inside=inside,
        current_lat_deg=0.0,
        current_lon_deg=20.0,
        density_factor=1.0,
        trajectories=15,
        compute_ms=1.0,
    )


def test_track_frame_along_and_across():
    """Heading east on the equator: 10° of longitude is 1,112 km downrange, 0 across;
    a point north is left of track (positive); heading north swaps them."""
    to = D.track_frame(0.0, 0.0, 90.0, R)
    along, cross = to(0.0, 10.0)
    assert along == pytest.approx(10 * KM_PER_DEG, rel=1e-9) and abs(cross) < 1e-9
    assert to(1.0, 0.0)[1] == pytest.approx(KM_PER_DEG, rel=1e-6)
    north = D.track_frame(0.0, 0.0, 0.0, R)
    assert north(10.0, 0.0)[0] == pytest.approx(10 * KM_PER_DEG, rel=1e-9)
    assert north(0.0, 1.0)[1] == pytest.approx(-KM_PER_DEG, rel=1e-6)  # east is right


def test_footprint_map_marks_and_lines():
    view = D.footprint_cells(footprint(), state(), 44, 17, R)
    rows = view.cells.plain()
    assert len(rows) == 17 and all(len(r) == 44 for r in rows)
    text = "\n".join(rows)
    assert text.count("X") == 1 and text.count("+") == 1
    (xr,) = [r for r, row in enumerate(rows) if "X" in row]
    (pr,) = [r for r, row in enumerate(rows) if "+" in row]
    xc, pc = rows[xr].index("X"), rows[pr].index("+")
    # the destination (lon 20, lat 0.5) is left of track (up) of the current point (lon 20, lat 0)
    assert xr < pr and abs(xc - pc) <= 1
    # crossrange spans 2° + margins over 17 rows: 0.5° is about 3.5 rows
    assert 2 <= pr - xr <= 5
    assert "#" in text  # boundary
    assert "|" in text and "·" in text  # constant-α lines run across track here, σ along
    assert "a30" in text or "a45" in text or "a60" in text
    # lon 15° .. 25° downrange; lat ±1° (+ margins) across, left of track up
    first, second = view.caption.split("\n")
    assert first.startswith("downrange → 1,668…2,780 km") and "X dest" in first
    assert second == "across ↑ 111 km left … 111 km right"
    assert all(len(line) <= 44 for line in (first, second))


def test_footprint_map_styles_and_skipped_trims():
    fp = footprint()
    fp.flags[:5] = [1] * 5  # α 30 row skipped out: no points, no α-30 line
    view = D.footprint_cells(fp, state(), 44, 17, R)
    styles = {st for row in view.cells.cells for _, st in row}
    assert {"alpha", "bank", "boundary", "dest", "pred"} <= styles
    assert "a30" not in "\n".join(view.cells.plain())


def test_footprint_map_waits_without_footprint():
    view = D.footprint_cells(None, state(), 44, 17)
    assert "waiting for guidance/footprint" in "\n".join(view.cells.plain())


@pytest.mark.parametrize("width", [30, 34, 50])
def test_instruments_fit_and_show_units(width):
    lim = D.Limits(load_g=10.0, heat_wpm2=2e6, temp_k=2500.0)
    nl = D.NearLimit(10.0)
    lines = D.plain(
        D.instrument_lines(state(speed_mps=7000.0, alt_m=72_400.0), lim, None, nl, width=width)
    )
    assert all(len(line) <= width for line in lines)
    text = "\n".join(lines)
    assert "72.4 km" in text
    assert "7,000 m/s" in text and "15,659 mph" in text[:400]  # 7000 / 0.44704
    assert "237,533 ft" in text or width < 34


def test_load_bar_marks_the_limit():
    b = "".join(t for t, _ in D.bar(5.0, 10.0, 20))
    assert b.startswith("[") and b.endswith("]") and len(b) == 22
    assert b.index("|") == 1 + 16  # limit at width / 1.25
    assert b.count("█") == 8  # 5 g of 12.5 g full scale
    styles = {s for _, s in D.bar(11.0, 10.0, 20)}
    assert "alert" in styles


def test_near_limit_time_is_sim_time_and_resets():
    nl = D.NearLimit(10.0)
    for k, g in enumerate([5, 9.5, 9.5, 10.5, 8]):
        nl.update(k * 0.5, g)
    # 9.5 at 0.5 s: counted over [0.5, 1.0]; 9.5 at 1.0 s, 10.5 at 1.5 s → 1.5 s near, 0.5 s over
    assert nl.near_s == pytest.approx(1.5) and nl.over_s == pytest.approx(0.5)
    nl.update(0.0, 2.0)  # the sim went back: reset
    assert nl.near_s == 0.0 and nl.over_s == 0.0


def _levels(sit, lim=D.Limits(heat_wpm2=2e6)):
    return D.warnings(sit, lim)


def test_warnings():
    fp, me = footprint(), "pilot-1"
    base = dict(footprint=fp, holder=me, me=me, state_age_s=0.01, command_age_s=0.5, command=None)
    assert _levels(D.Situation(state=state(), **base)) == []
    w = _levels(D.Situation(state=state(load_g=8.5), **base))
    assert w[0][0] == "caution" and "approaching the 10 g limit" in w[0][1]
    w = _levels(D.Situation(state=state(load_g=10.4), **base))
    assert w[0] == ("alert", "LOAD 10.4 g OVER the 10 g limit")
    w = _levels(D.Situation(state=state(heat_rate_wpm2=1.7e6), **base))
    assert any("HEAT 170 W/cm² approaching 200" in t for _, t in w)
    # climbing at 7.9 km/s at 80 km: above circular speed (7.8 km/s there)
    w = _levels(D.Situation(state=state(fpa_deg=0.5, speed_mps=7900.0, alt_m=80e3), **base))
    assert w[0][0] == "alert" and "SKIP-OUT RISK" in w[0][1]
    assert not any(
        "SKIP" in t
        for _, t in _levels(D.Situation(state=state(fpa_deg=-0.5, speed_mps=7900.0), **base))
    )
    w = _levels(D.Situation(state=state(), **{**base, "footprint": footprint(inside=False)}))
    assert ("alert", "DESTINATION OUTSIDE THE FOOTPRINT") in w
    w = _levels(D.Situation(state=state(), **{**base, "command_age_s": 5.0}))
    assert ("alert", "GUIDANCE LOST: no command for 5 s") in w
    w = _levels(D.Situation(state=state(), **{**base, "state_age_s": 3.0}))
    assert w[0] == ("alert", "SIM SILENT: no state for 3 s")
    w = _levels(D.Situation(state=state(), **{**base, "holder": "autopilot"}))
    assert ("info", "AUTOPILOT has control (a takes it back)") in w
    w = _levels(
        D.Situation(state=state(), **{**base, "holder": "pilot-1", "me": "c2", "observer": True})
    )
    assert ("info", "OBSERVER: control held by pilot-1") in w
    w = _levels(D.Situation(state=state(), **{**base, "state_age_s": 9.0, "sim_gone": True}))
    assert w[0] == ("alert", "SIM GONE: the sim node left the session (q quits)")
    assert not any("SILENT" in t for _, t in w)
    w = _levels(D.Situation(sim_gone=True, me=me, holder=None))
    assert w[0][1].startswith("SIM GONE")
    w = _levels(D.Situation(state=state(load_g=11.0), **{**base, "outcome": "end_of_entry"}))
    assert w == [("info", "ENTRY ENDED: end_of_entry (q quits)")]  # no alarms after the end


def command(**kw):
    """A guidance/command: the recommended trim and the trim flown, each with its miss."""
    d = dict(
        t_ns=0,
        predicted_lat_deg=0.5,
        predicted_lon_deg=20.0,
        predicted_miss_m=200.0,
        miss_along_m=-150.0,
        miss_cross_m=132.0,
        current_lat_deg=0.4,
        current_lon_deg=20.1,
        current_miss_m=13_000.0,
        current_miss_along_m=12_300.0,
        current_miss_cross_m=-4_100.0,
    )
    d.update(kw)
    return guidance_command(**d)


def test_the_miss_line_says_how_far_off_in_words():
    """Along the ground track long / short, across it left / right; the recommendation's
    miss beside; a part under MISS_ON_M not said; a skip-out said as such."""
    assert D.miss_words(12_300.0, -4_100.0) == "12.3 km long, 4.1 km left"
    assert D.miss_words(-612_000.0, 30.0) == "612 km short"
    assert D.miss_words(10.0, -20.0) == "on target"
    lines = D.plain(D.miss_lines(command()))
    assert lines == ["MISS +now 12.3 km long, 4.1 km left", "     orec 0.1 km short, 0.1 km right"]
    far = D.plain(D.miss_lines(command(reachable=False, reason="too_short")))
    assert far[1].endswith("(too short)")
    gone = D.plain(
        D.miss_lines(
            command(
                current_lat_deg=None,
                current_lon_deg=None,
                current_miss_m=None,
                current_miss_along_m=None,
                current_miss_cross_m=None,
            )
        )
    )
    assert gone[0] == "MISS +now no landing (skips out)"
    assert D.miss_lines(command(predicted_miss_m=None)) == []  # no destination
    # in the instruments, under the range to go, within the panel's width
    text = D.plain(D.instrument_lines(state(), D.Limits(), command(), width=40))
    k = next(i for i, t in enumerate(text) if t.startswith("TO GO"))
    assert text[k + 1].startswith("MISS +now 12.3 km long")


def test_the_caution_comes_after_stray_s_off_the_recommendation():
    """σ flown −6° against a recommended +45.6° (as a pilot flew it): nothing before
    STRAY_S of sim time, the caution from then on; back on the recommendation, gone; a
    reversal being flown (the error closing at 20°/s) does not count."""
    w = D.StrayWatch()
    cmd, me = command(), "pilot-1"
    base = dict(footprint=footprint(), holder=me, me=me, state_age_s=0.01, command_age_s=0.1)

    def caution(st):
        return [
            t
            for lvl, t in D.warnings(
                D.Situation(state=st, command=cmd, stray=w, **base), D.Limits()
            )
            if t.startswith("OFF GUIDANCE")
        ]

    for k in range(int(D.STRAY_S * 10)):
        st = state(bank_deg=-6.0, t_ns=k * 100_000_000)
        w.update(k * 0.1, st, cmd)
        assert not caution(st), k
    st = state(bank_deg=-6.0, t_ns=int(D.STRAY_S * 1e9) + 100_000_000)
    w.update(D.STRAY_S + 0.1, st, cmd)
    assert caution(st) == ["OFF GUIDANCE 5 s: σ -6° (rec +46°)"]
    # another pilot's flight: not this console's caution
    assert not [
        t
        for _, t in D.warnings(
            D.Situation(state=st, command=cmd, stray=w, **{**base, "holder": "autopilot"}),
            D.Limits(),
        )
        if t.startswith("OFF")
    ]
    w.update(D.STRAY_S + 0.2, state(bank_deg=40.0), cmd)  # within 10° of the recommendation
    assert w.off_s == 0.0
    # a reversal from -80° toward +45.6° at 20°/s: closing, never counted
    r = D.StrayWatch()
    for k in range(60):
        b = min(-80.0 + 2.0 * k, 45.6)
        r.update(k * 0.1, state(bank_deg=b), cmd)
        assert not r.caution
    # a hold reason recommends nothing
    h = D.StrayWatch()
    for k in range(100):
        h.update(k * 0.1, state(bank_deg=-6.0), command(reason="coast"))
    assert h.off_s == 0.0


def test_the_recommended_marker_stays_visible_over_the_destination():
    """`o` landing in the destination's cell is drawn `@` (and said in the caption), not
    hidden under `X`; `+` there is `*`."""
    fp = footprint(dest=(0.5, 20.0))
    on = command(predicted_lat_deg=0.5, predicted_lon_deg=20.0)
    view = D.footprint_cells(fp, state(), 44, 17, R, on)
    text = "\n".join(view.cells.plain())
    assert "@" in text and "X" not in text and "o" not in text.replace("no", "")
    assert "@ o on X" in view.caption
    off = command(predicted_lat_deg=-0.8, predicted_lon_deg=16.0)
    text = "\n".join(D.footprint_cells(fp, state(), 44, 17, R, off).cells.plain())
    assert "X" in text and "o" in text and "@" not in text
    fp2 = footprint(dest=(0.0, 20.0))  # the current trim lands at (0, 20)
    text = "\n".join(D.footprint_cells(fp2, state(), 44, 17, R, off).cells.plain())
    assert "*" in text and "X" not in text


def test_the_heat_load_and_the_drag_body_say_what_they_are():
    lines = D.plain(D.instrument_lines(state(), D.Limits(), None, width=50))
    text = "\n".join(lines)
    assert "kJ/cm² heat load so far" in text and "Q " not in text
    assert "drag body" not in text  # a vehicle without one
    utia = D.Limits(drag_body=True)
    text = "\n".join(D.plain(D.instrument_lines(state(drag_body_attached=True), utia, width=50)))
    assert "drag body towed (j drops it)" in text
