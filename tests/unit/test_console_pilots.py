"""The console's stick, the bumpless take-over, the human pilot model, session
files and the joystick shaping: pure parts, no bus."""

import math
import os

import pytest

from contract import sessions
from pilot_console import joystick
from pilot_console.controls import Stick
from pilot_node.humanpilot import HumanModelPilot
from pilot_node.pilots import Bumpless, RateLimiter
from pilot_node.registry import from_spec
from tests.conftest import guidance_command
from tests.unit.test_console_display import state


def test_stick_engages_bumplessly_steps_and_clamps():
    s = Stick((0.0, 60.0), 80.0)
    assert not s.nudge(alpha_steps=1) and s.command() == (None, None, False)
    s.engage(state(alpha_cmd_deg=45.0, bank_cmd_deg=30.0))
    assert s.command() == (45.0, 30.0, False)  # starts from what the sim flies
    s.nudge(alpha_steps=3, bank_steps=-2)
    assert s.command()[:2] == (46.5, 26.0)
    s.nudge(alpha_steps=100, bank_steps=100)
    assert s.command()[:2] == (60.0, 80.0)  # the vehicle's range
    s.reverse()
    assert s.command()[1] == -80.0
    s.jettison_now()
    assert s.command()[2] is True


def test_rate_limiter_and_reset():
    r = RateLimiter(10.0)
    assert r.step(5.0, 0.0) == 5.0  # first value: no ramp
    assert r.step(50.0, 1.0) == 15.0 and r.step(50.0, 1.5) == 20.0
    assert r.step(None, 2.0) == 20.0  # no target: holds
    assert r.step(-3.0, 0.5) == -3.0  # time went back: reseeded


class Fixed:
    name = "fixed"

    def __init__(self, a, b):
        self.a, self.b = a, b

    def command(self, st):
        return self.a, self.b, False


def test_bumpless_ramps_from_the_sims_command_then_passes_through():
    p = Bumpless(Fixed(50.0, -40.0), alpha_rate_dps=5.0, bank_rate_dps=10.0)
    assert p.command(state(t_ns=0))[:2] == (50.0, -40.0)  # not engaged: pass-through
    p.engage()
    t0 = 100.0
    out = [
        p.command(state(t_ns=round((t0 + k * 0.5) * 1e9), alpha_cmd_deg=45.0, bank_cmd_deg=30.0))[
            :2
        ]
        for k in range(16)
    ]
    assert out[0] == (45.0, 30.0)  # no jump at the hand-over
    steps = [(abs(b[0] - a[0]), abs(b[1] - a[1])) for a, b in zip(out, out[1:])]
    assert max(s[0] for s in steps) <= 2.5 + 1e-9 and max(s[1] for s in steps) <= 5.0 + 1e-9
    assert out[-1] == (50.0, -40.0) and not p.ramping


def guidance(step, alpha, bank):
    return guidance_command(
        step=step,
        t_ns=0,
        alpha_deg=alpha,
        bank_deg=bank,
        peak_load_g=1.0,
        peak_heat_rate_wpm2=0.0,
        time_to_go_s=100.0,
        trajectories=1,
    )


def _fly_model(script=((0, 50.0, 30.0), (100, 50.0, -30.0)), **opts):
    """The model at 10 Hz for 30 s, from the controls at (40, 0); each state
    commands what the model answered the last (as the sim does). Guidance says the
    script's (α, σ) from its step on: by default (50, 30) from t = 0, then (50, -30)
    from t = 10 s (a bank reversal). Returns [(t, alpha, bank)]."""
    p = HumanModelPilot(every_steps=None, **opts)
    p.guide.stale_s = 1e9
    cmds = {k: (a, b) for k, a, b in script}
    out = []
    a, b = 40.0, 0.0
    for k in range(300):
        t = k * 0.1
        if k in cmds:
            p.on_message("guidance/command", guidance(k, *cmds[k]))
        a, b, _ = p.command(state(step=k, t_ns=round(t * 1e9), alpha_cmd_deg=a, bank_cmd_deg=b))
        out.append((t, a, b))
    return out


def test_human_model_reacts_late_moves_at_finite_rate_and_is_noisy():
    out = _fly_model(
        reaction_s=0.5,
        noise_alpha_deg=0.5,
        noise_bank_deg=2.0,
        alpha_rate_dps=3.0,
        bank_rate_dps=8.0,
        seed=1,
    )
    # it starts where the controls are and does nothing before its reaction time
    assert all((a, b) == (40.0, 0.0) for t, a, b in out if t < 0.5 - 1e-9)
    rates = [(abs(b[1] - a[1]) / 0.1, abs(b[2] - a[2]) / 0.1) for a, b in zip(out, out[1:])]
    assert max(r[0] for r in rates) <= 3.0 + 1e-6
    # σ at the hand's rate, but for the reversal key at t = 10.5 s (step 104 → 105)
    assert max(r[1] for i, r in enumerate(rates) if i != 104) <= 8.0 + 1e-6
    # settled near (50, 30) before the reversal; noise 2σ ≈ 1° / 4°
    a9, b9 = out[95][1:]
    assert abs(a9 - 50.0) < 2.0 and abs(b9 - 30.0) < 8.0 and (a9, b9) != (50.0, 30.0)
    # the reversal a reaction time late, in one keystroke: σ → −σ, then noisy aims at −30
    assert out[104][2] > 0.0 and out[105][2] == -out[104][2]
    assert all(-38.0 < b < -22.0 for _, _, b in out[120:])
    # without noise: it settles exactly, and reverses exactly, a reaction time late
    quiet = _fly_model(reaction_s=0.5, noise_alpha_deg=0.0, noise_bank_deg=0.0, seed=1)
    assert [b for _, _, b in quiet[90:105]] == [30.0] * 15  # t 9.0 .. 10.4 s
    assert [b for _, _, b in quiet[105:]] == [-30.0] * 195


def test_human_model_noise_is_on_the_size_of_the_bank_never_its_sign():
    for rec in (1.0, -1.0):  # 2° of noise about ±1°: a third of the aims cross zero
        out = _fly_model(((0, 50.0, rec),), noise_bank_deg=2.0, seed=5)
        banks = [b for _, _, b in out[20:]]
        assert all(b * rec >= 0.0 for b in banks) and len(set(banks)) > 10


def test_human_model_leaves_alone_a_control_recommended_as_commanded():
    # the capsule's guidance recommends the α it is commanded: α is not touched (a noisy
    # aim at that echo would be a random walk), σ is flown with its noise
    out = _fly_model(((0, 40.0, 30.0),), noise_alpha_deg=0.5, noise_bank_deg=2.0, seed=2)
    assert {a for _, a, _ in out} == {40.0}
    assert len({b for _, _, b in out[50:]}) > 10
    # a recommendation 0.1° away is acted on, with its noise
    out = _fly_model(((0, 40.1, 30.0),), noise_alpha_deg=0.5, noise_bank_deg=2.0, seed=2)
    assert len({a for _, a, _ in out[50:]}) > 10


def test_human_model_is_repeatable_and_seeded():
    assert _fly_model(seed=3) == _fly_model(seed=3)
    assert _fly_model(seed=3) != _fly_model(seed=4)


def test_human_model_spec():
    p = from_spec("human-model:reaction_s=0.8,seed=2")
    assert isinstance(p, HumanModelPilot) and p.reaction_s == 0.8 and p.seed == 2
    for bad, msg in (
        ("human-model:speed=3", "expected key=value"),
        ("human-model:reaction_s=x", "is not a number"),
        ("human-model:reaction_s=-1", ">= 0"),
        ("human-model:reaction_s=nan", "finite"),
    ):
        with pytest.raises(ValueError, match=msg):
            from_spec(bad)


def test_session_files(tmp_path, monkeypatch):
    monkeypatch.setenv("REENTRY_RUNTIME_DIR", str(tmp_path))
    sessions.write("s1", {"recorder": ["tcp/127.0.0.1:2"], "sim": ["tcp/127.0.0.1:1"]})
    doc = sessions.read("s1")
    assert sessions.connect_endpoints(doc) == ["tcp/127.0.0.1:1", "tcp/127.0.0.1:2"]
    with pytest.raises(sessions.SessionError, match="no running session 'nope'.*running: s1"):
        sessions.read("nope")
    with pytest.raises(sessions.SessionError, match="letters, digits"):
        sessions.read("../etc")
    # a launcher that died: its file is stale
    (tmp_path / "s2.json").write_text('{"pid": 999999999, "endpoints": {}}')
    with pytest.raises(sessions.SessionError, match="not running any more"):
        sessions.read("s2")
    (tmp_path / "s3.json").write_text("{not json")
    with pytest.raises(sessions.SessionError, match="unreadable"):
        sessions.read("s3")
    sessions.remove("s1")
    assert not os.path.exists(tmp_path / "s1.json")


def test_joystick_shaping():
    assert joystick.shaped(0.05) == 0.0 and joystick.shaped(-0.08) == 0.0  # deadband
    assert joystick.shaped(0.0801) == pytest.approx(0.0, abs=1e-3)  # continuous edge
    assert joystick.shaped(1.0) == 1.0 and joystick.shaped(-2.0) == -1.0
    assert 0 < joystick.shaped(0.5) < 0.5  # fine near centre
    da, db = joystick.rates(-1.0, 1.0)
    assert (da, db) == (joystick.ALPHA_RATE_DPS, joystick.BANK_RATE_DPS)
    assert math.isclose(joystick.rates(0.0, -0.5)[1], -joystick.shaped(0.5) * 20.0)


def test_joystick_reads_a_gamepads_events():
    """The evdev reader on a gamepad's event stream (real evdev events and axis
    info; there is no /dev/input on the test machines, so the device is a
    stand-in that yields them): full right, full forward, button A."""
    pytest.importorskip("evdev")
    import threading
    import time

    from evdev import AbsInfo, InputEvent, ecodes

    done = threading.Event()
    axis = AbsInfo(value=128, min=0, max=255, fuzz=0, flat=0, resolution=0)

    class Pad:
        def capabilities(self, absinfo=True):
            return {ecodes.EV_ABS: [(ecodes.ABS_X, axis), (ecodes.ABS_Y, axis)]}

        def read_loop(self):
            yield InputEvent(0, 0, ecodes.EV_ABS, ecodes.ABS_X, 255)  # roll: full right
            yield InputEvent(0, 0, ecodes.EV_ABS, ecodes.ABS_Y, 0)  # pitch: full back
            yield InputEvent(0, 0, ecodes.EV_KEY, ecodes.BTN_SOUTH, 1)
            done.set()
            time.sleep(60)

    js = joystick.Joystick(Pad())
    assert done.wait(5)
    time.sleep(0.05)
    da, db, pressed = js.poll(0.1)
    assert da == pytest.approx(0.1 * joystick.ALPHA_RATE_DPS)  # pulled back: α up, 5°/s
    assert db == pytest.approx(0.1 * joystick.BANK_RATE_DPS)  # full right: σ up, 20°/s
    assert pressed == ["reverse"] and js.poll(0.1)[2] == []
