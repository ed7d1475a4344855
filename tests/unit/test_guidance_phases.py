"""Guidance answers every state of every phase; the autopilot waits less than the sim;
a reset forgets everything. Pure logic (guidance_node.guidance, pilot_node.pilots),
on the presets' own states from `Simulation`."""

import dataclasses
import math

import msgspec
import numpy as np
import pytest

from contract import messages as M
from guidance_node import landing
from guidance_node.guidance import Guidance
from guidance_node.predictor import Predictor
from pilot_node.pilots import AutopilotPilot
from reentry import closedloop
from simnode.scenario import load
from simnode.sim.simulation import Simulation


def _states(preset, n, rate_hz=10.0):
    sim = Simulation(load(preset).with_rate(rate_hz))
    out = [sim.state_message()]
    for _ in range(n):
        sim.tick()
        out.append(sim.state_message())
        if sim.done:
            break
    return out


def _wire(msg):
    """Through the contract, as a node sends it (a value the wire refuses raises)."""
    return M.decode(M.BY_TYPE[type(msg)].name, M.encode(msg))


def test_the_reasons_are_a_closed_set_in_the_contract():
    reasons = set(M.GuidanceReason.__args__)
    assert M.NOT_REACHABLE_REASONS | M.HOLD_REASONS == reasons
    assert not M.NOT_REACHABLE_REASONS & M.HOLD_REASONS
    bad = msgspec.json.encode(
        {**msgspec.to_builtins(_answer("etkin-glider-earth")), "reason": "because"}
    )
    with pytest.raises(M.MessageError):
        M.decode("guidance/command", bad)


def _answer(preset, **kw):
    sc = load(preset).with_rate(10.0)
    st = _states(preset, 0)[0]
    return Guidance(sc).command(st, **kw)


def _above_interface(km=40.0):
    """The lecture glider's preset started `km` above its entry interface."""
    from importlib import resources

    from simnode.scenario import parse

    text = resources.files("simnode.scenarios").joinpath("etkin-glider-earth.toml").read_text()
    ei = load("etkin-glider-earth").model.ei_alt_m
    text = text.replace("[entry]\n", f"[entry]\naltitude_m = {ei + km * 1000.0}\n", 1)
    return parse(text, "above.toml").with_rate(10.0)


def test_coast_above_the_interface_is_answered_from_the_coasting_state():
    """Started 40 km above the interface, with a destination: guidance answers `coast`,
    holding the trim flown, with that trim's landing (and miss) predicted from the
    coasting state; the footprint too."""
    sc = _above_interface()
    sim = Simulation(sc)
    st = sim.state_message()
    assert st.phase == "exo"
    g = Guidance(sc)
    g.observe(st)
    c = _wire(g.command(st))
    assert c.reason == "coast" and (c.alpha_deg, c.bank_deg) == (sc.alpha_deg, sc.bank_deg)
    assert c.predicted_miss_m is not None and c.predicted_miss_m > 0
    fp = _wire(g.footprint(st))
    assert len(fp.landing_lat_deg) > 1 and not all(f & 8 for f in fp.flags)
    assert fp.destination_inside is not None
    # the coast's landing is the trim's landing: the open-loop flight's, to 2 km
    from simnode.physics.frames import great_circle_m
    from simnode.sim.trajectory import fly

    s, _ = fly(sc)
    assert (
        great_circle_m(
            c.predicted_lat_deg,
            c.predicted_lon_deg,
            s["landing_lat_deg"],
            s["landing_lon_deg"],
            sc.model.planet.radius_m,
        )
        < 2000.0
    )


def test_no_destination_holds_the_trim_flown_where_it_lands_within_the_limits():
    c = _wire(_answer("mars-etkin-glider"))
    sc = load("mars-etkin-glider")
    assert c.reason == "no_destination" and not c.reachable
    assert (c.alpha_deg, c.bank_deg) == (sc.alpha_deg, sc.bank_deg)
    assert c.detail == "no destination: holding the trim flown, which lands within the limits"
    assert c.predicted_miss_m is None and c.time_to_go_s > 0


def _capsule_lift_up_nowhere():
    """The lunar-return capsule with no destination, lift up (σ 0): it skips out."""
    return dataclasses.replace(
        load("lunar-return-capsule").with_rate(10.0), destination=None, bank_deg=0.0
    )


def test_no_destination_recommends_the_nearest_trim_that_lands_within_the_limits():
    sc = _capsule_lift_up_nowhere()
    st = Simulation(sc).state_message()
    pr = Predictor(sc)
    assert pr.predict(st, [(sc.alpha_deg, 0.0)]).skipped_out[0]
    c = _wire(Guidance(sc).command(st))
    assert c.reason == "no_destination" and c.alpha_deg == sc.alpha_deg
    assert c.detail.startswith("no destination: the trim nearest to the one flown that lands")
    rec = pr.predict(st, [(c.alpha_deg, c.bank_deg)])
    assert rec.valid[0] and rec.landed[0] and c.peak_load_g <= sc.model.load_limit_g
    # nearer to the trim flown by the search's resolution, no trim lands within the limits
    step = c.bank_deg / landing.SEGMENT_STEPS / 2**landing.BISECTIONS
    assert 0.0 < step < 2.0, step
    nearer = c.bank_deg - 1.01 * step * np.arange(1, 4)
    assert not np.any(pr.predict(st, np.stack([np.full(3, c.alpha_deg), nearer], 1)).valid)


@pytest.mark.parametrize("mode", ["wingrove", "predictor-corrector"])
def test_the_autopilot_flies_it_and_lands_instead_of_skipping_out(mode):
    sc = _capsule_lift_up_nowhere()
    sim = Simulation(sc)
    while not sim.done:
        sim.tick()
    assert sim.summary()["outcome"] == "skipped_out"  # the trim held, open loop
    f = closedloop.fly(sc, "autopilot", mode=mode, rate_hz=10.0)
    assert f.summary["outcome"] == "landed", f.summary["outcome"]
    assert not f.summary["limits_exceeded"], f.summary["limits_exceeded"]
    assert set(f.reasons) <= {"no_destination", "coast", "ended"}, f.reasons


def test_a_body_without_lift_gets_no_lift_and_a_one_point_footprint():
    sc = load("ballistic-plunge").with_rate(10.0)
    g = Guidance(sc)
    st = _states("ballistic-plunge", 0)[0]
    c = _wire(g.command(st))
    assert c.reason == "no_lift"
    fp = _wire(g.footprint(st))
    assert len(fp.landing_lat_deg) == 1 and math.isfinite(fp.landing_lat_deg[0])


def test_the_drag_body_and_its_jettison_rule_are_in_the_prediction():
    """utia-transition drops its drag body at the match point: the held trim's landing
    predicted at the start is where the open-loop flight lands (2 s steps against the
    sim's 0.01 s: within 2 km of a 1,400 s flight of some 5,000 km)."""
    from simnode.physics.frames import great_circle_m
    from simnode.sim.trajectory import fly

    sc = load("utia-transition").with_rate(10.0)
    c = _wire(Guidance(sc).command(_states("utia-transition", 0)[0]))
    s, _ = fly(sc)
    assert s["jettison_t_s"] is not None
    d = great_circle_m(
        c.predicted_lat_deg,
        c.predicted_lon_deg,
        s["landing_lat_deg"],
        s["landing_lon_deg"],
        sc.model.planet.radius_m,
    )
    assert d < 2000.0, d


def test_the_end_and_a_pause_are_answered_and_say_so():
    sc = load("etkin-glider-earth").with_rate(10.0)
    g = Guidance(sc)
    st = _states("etkin-glider-earth", 0)[0]
    g.observe(st)
    first = _wire(g.command(st))
    assert first.reason is None and first.reachable
    paused = _wire(g.command(msgspec.structs.replace(st, paused=True), paused=True))
    assert paused.reason == "paused" and paused.trajectories == 0
    assert (paused.alpha_deg, paused.bank_deg) == (first.alpha_deg, first.bank_deg)
    end = msgspec.structs.replace(st, phase="ended", step=7000)
    assert g.due(end).command and not g.due(end).footprint
    e = _wire(g.command(end))
    assert e.reason == "ended" and e.predicted_miss_m == st.range_to_go_m


def test_lockstep_answers_each_due_step_once():
    sc = load("etkin-glider-earth").with_rate(10.0)
    g = Guidance(sc, every_steps=20, footprint_every_steps=200)
    sts = _states("etkin-glider-earth", 40)
    due = []
    for st in sts + [sts[40]] * 3:  # a paused sim repeats its state
        g.observe(st)
        d = g.due(st)
        if d.command:
            g.command(st)
            due.append(st.step)
    assert due == [0, 20, 40]


def test_a_reset_forgets_every_memory():
    """A step that goes back: a fresh predictor (density, L/D, the steering's memories
    kept on it), no warm start, every step due again: the answers are the first's."""
    sc = load("lunar-return-capsule").with_rate(10.0)
    sts = _states("lunar-return-capsule", 1500)
    g = Guidance(sc)
    first = []
    for st in sts:
        g.observe(st)
        if g.due(st).command:
            first.append(g.command(st))
    assert g.predictor.density_samples > 0
    old = g.predictor
    again = []
    for st in sts:
        g.observe(st)
        if g.due(st).command:
            again.append(g.command(st))
    assert g.resets == 1 and g.predictor is not old
    strip = lambda cs: [
        {k: v for k, v in msgspec.to_builtins(c).items() if k != "compute_ms"} for c in cs
    ]
    assert strip(again) == strip(first)


def test_the_autopilot_waits_for_guidance_less_than_the_sim_waits_for_it():
    ap = AutopilotPilot(every_steps=20)
    assert ap.wait_s == M.guidance_wait_s(M.LOCKSTEP_TIMEOUT_S) < M.LOCKSTEP_TIMEOUT_S
    assert M.guidance_wait_s(2.0) < 2.0


def _cmd(step, bank):
    from tests.unit.test_console_pilots import guidance

    return guidance(step, 40.0, bank)


def test_the_autopilot_never_flies_a_command_of_the_path_before_a_reset():
    """States 0..40 and their commands; a reset; the command guidance computed for step
    40 before it arrives late. On the new path, at step 40, the autopilot waits for the
    new command, not the stale one."""
    import threading

    from tests.unit.test_console_display import state

    ap = AutopilotPilot(every_steps=20, wait_s=0.5)
    for k, b in ((0, 10.0), (20, 20.0)):
        ap.on_message("guidance/command", _cmd(k, b))
        assert ap.command(state(step=k, t_ns=k * 10**8))[1] == b
    ap.command(state(step=30, t_ns=30 * 10**8))
    ap.command(state(step=0, t_ns=0))  # the reset reaches the pilot
    ap.on_message("guidance/command", _cmd(40, -99.0))  # late, from the old path
    ap.on_message("guidance/command", _cmd(0, 11.0))  # the new path's first
    assert ap.command(state(step=0, t_ns=0))[1] == 11.0
    ap.on_message("guidance/command", _cmd(20, 21.0))
    assert ap.command(state(step=20, t_ns=20 * 10**8))[1] == 21.0
    threading.Timer(0.1, lambda: ap.on_message("guidance/command", _cmd(40, 41.0))).start()
    assert ap.command(state(step=40, t_ns=40 * 10**8))[1] == 41.0
    assert not ap.holding


def test_the_autopilot_holds_then_waits_briefly_until_guidance_speaks_again():
    import time

    from tests.unit.test_console_display import state

    ap = AutopilotPilot(every_steps=20, wait_s=0.4)
    ap.on_message("guidance/command", _cmd(0, 10.0))
    assert ap.command(state(step=0, t_ns=0))[1] == 10.0
    t0 = time.monotonic()
    assert ap.command(state(step=20, t_ns=2 * 10**9))[1] == 10.0  # held
    assert ap.holding and 0.35 < time.monotonic() - t0 < 2.0
    t0 = time.monotonic()
    assert ap.command(state(step=40, t_ns=4 * 10**9))[1] == 10.0
    assert time.monotonic() - t0 < 0.2  # 5 % of the wait, not all of it
    ap.on_message("guidance/command", _cmd(60, 12.0))
    assert ap.command(state(step=60, t_ns=6 * 10**9))[1] == 12.0 and not ap.holding


def test_bank_only_guidance_holds_the_trim_alpha_not_the_pilots_error():
    """A capsule whose pilot commands α 25° (its trim is 20°): the recommendation is
    the trim's α, so a pilot's α error is never handed back as the advice."""
    sc = load("lunar-return-capsule").with_rate(10.0)
    st = msgspec.structs.replace(_states("lunar-return-capsule", 0)[0], alpha_cmd_deg=25.0)
    for mode in ("wingrove", "predictor-corrector"):
        c = Guidance(sc, mode).command(st)
        assert c.mode in ("bank_only", "predictor_corrector")
        assert c.alpha_deg == sc.alpha_deg == 20.0, mode


@pytest.mark.parametrize(
    "seed,vehicle,kind,reason",
    [(59, "custom-lifting", "inside", "too_short"), (43, "glider", "outside", "too_long")],
)
def test_a_plan_that_does_not_land_is_never_the_recommendation(seed, vehicle, kind, reason):
    """Generated scenarios flown by the predictor-corrector. Seed 59, a lifting body
    (L/D 1.3): its plan answers `too_short` and skips out. Seed 43, the glider with its
    destination out of reach: its longest plan all but skips out (its apogee within the
    near-skip margin of the interface), and the vehicle, flying it, climbed out from
    44 km. The trim nearest to the one flown that lands is recommended instead, and the
    autopilot lands."""
    from reentry import scenariogen

    g = scenariogen.generate(seed)
    assert g.vehicle == vehicle and g.kind == kind
    f = closedloop.fly(g.scenario(), "autopilot", mode="predictor-corrector", rate_hz=10.0)
    assert f.summary["outcome"] == "landed", f.summary["outcome"]
    assert not f.summary["limits_exceeded"], f.summary["limits_exceeded"]
    assert f.reasons.get(reason, 0) > 0  # out of reach, and said so
