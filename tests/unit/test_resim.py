"""Re-simulation and schema upgrades on MCAP files written in-process with the
recorder's own writer (McapLog), no bus.

The "session" here steps the same Simulation and ControlGate the sim node
does, in the node's order (controls arrive between ticks and apply at the next
one; paused iterations apply controls and publish the state without a tick; a
reset starts over), with controls arriving late and irregularly, as over a
real-time link. tests/system/test_replay.py does the same with real processes.
"""

from __future__ import annotations

import random

import msgspec
import pytest

from contract import messages as M
from flightlog import upgrade
from flightlog.logtool import LogError, load
from flightlog.reader import ReadReport, read_mcap
from flightlog.recorder import McapLog
from flightlog.resim import resim
from simnode.scenario import load as load_scenario
from simnode.scenario import parse
from simnode.sim.control import ControlGate
from simnode.sim.simulation import Simulation

SCENARIO = "etkin-glider-earth"
# the lecture glider already inside the atmosphere, so that every command moves it
# (above the entry interface α and σ turn the vehicle but not its path)
MID_ENTRY_TOML = """
[meta]
name = "mid-entry-glider"
[planet]
name = "earth"
atmosphere = "etkin1961"
rotating = false
[vehicle]
preset = "etkin-glider"
[entry]
altitude_m = 70000.0
speed_mps = 7000.0
fpa_deg = -1.0
heading_deg = 90.0
lat_deg = 0.0
lon_deg = 0.0
[control]
alpha_deg = 63.0
bank_deg = 0.0
"""


def write_session(
    path,
    *,
    steps=300,
    pause_at=None,
    reset_at=None,
    drop_controls=False,
    state_version=2,
    tamper=None,
    seed=1,
    physics=None,
):
    """A real-time-like session to `path`; returns the states written. physics: the
    `versions` metadata's physics hash to write (default: none, as in a unit log)."""
    sc = parse(MID_ENTRY_TOML, "mid-entry.toml").with_rate(25)
    rng = random.Random(seed)
    sim = Simulation(sc)
    v = sc.model.vehicle
    gate = ControlGate((v.alpha_min_deg, v.alpha_max_deg), v.bank_max_deg, "p1")
    log = McapLog(str(path), "unit")
    epoch = 1_700_000_000_000_000_000
    log.add("sim/scenario", epoch, epoch, M.encode(sc.info(epoch)))
    applied = None
    seq = 0
    states = []
    last_t = 0

    def put(topic, msg, t_ns):
        payload = M.encode(msg)
        if topic == "sim/state" and state_version != 2:
            d = msgspec.json.decode(payload)
            for k in ("control_seq", "control_pilot_id"):
                d.pop(k)
            d["schema_version"] = state_version
            payload = msgspec.json.encode(d)
        log.add(topic, epoch + t_ns, epoch + t_ns, payload)

    def publish(paused=False):
        nonlocal last_t
        pilot, cseq = applied if applied else ("", -1)
        st = sim.state_message(paused, cseq, pilot)
        states.append(st)
        last_t = st.t_ns
        put("sim/state", st, st.t_ns)

    publish()
    k = 0
    while k < steps and not sim.done:
        # 0-3 controls arrive between two ticks (late, bunched, or none)
        for _ in range(rng.choice((0, 1, 1, 1, 2, 3))):
            seq += 1
            ctl = M.make(
                M.PilotControl,
                pilot_id="p1",
                seq=seq,
                step=sim.tick_index,
                alpha_deg=rng.choice((None, rng.uniform(20, 85), 95.0)),
                bank_deg=rng.choice((None, rng.uniform(-90, 90))),
            )
            sent = ctl if tamper is None else tamper(ctl)
            if not drop_controls:
                put("pilot/control", sent, last_t)
            gate.submit(M.encode(ctl))
        paused = pause_at is not None and pause_at <= k < pause_at + 5
        if reset_at is not None and k == reset_at:
            sim.reset()
            applied, gate.latest = None, None
            put("sim/event", M.make(M.SimEvent, step=1, t_ns=20_000_000, event="reset"), 0)
        msg = gate.latest
        if msg is not None and ("p1", msg.seq) != applied:
            applied = ("p1", msg.seq)
            sim.command(msg.alpha_deg, msg.bank_deg, msg.jettison)
        if not paused:
            sim.tick()
        publish(paused)
        k += 1
    if physics is not None:
        log.metadata("versions", {"physics": physics})
    log.close()
    return states


def test_a_real_time_session_with_pause_and_reset_resims_bit_for_bit(tmp_path):
    path = tmp_path / "s.mcap"
    states = write_session(path, pause_at=60, reset_at=150)
    rep = resim(load(str(path)))
    assert rep.exact and rep.identical_states == rep.states_compared == len(states)
    assert rep.max_position_deviation_m == 0.0 and rep.max_speed_deviation_mps == 0.0
    assert rep.segments == 2 and rep.paused_states == 5 and rep.inputs_applied > 100
    assert rep.controls_missing == 0 and rep.gaps == 0


def test_a_changed_input_shows_as_a_deviation(tmp_path):
    """The comparison can fail: recorded controls that differ from the flown ones show."""
    path = tmp_path / "s.mcap"

    def tamper(ctl):
        # the recorded copy, not what the sim got: the bank mirrored (the vehicle's bank
        # rate limit hides small changes of a command that changes every tick)
        if 40 <= ctl.seq <= 60 and ctl.bank_deg is not None:
            return msgspec.structs.replace(ctl, bank_deg=-ctl.bank_deg)
        return ctl

    write_session(path, tamper=tamper)
    rep = resim(load(str(path)))
    assert not rep.exact and rep.max_position_deviation_m > 0.0
    assert rep.first_difference.startswith("step ") and rep.max_deviation_step > 20
    assert rep.identical_states >= 20  # up to the first tampered control
    from reentry.cli import main

    assert main(["resim", str(path)]) == 1


def test_without_the_controls_the_states_commands_are_used_and_said(tmp_path):
    path = tmp_path / "s.mcap"
    write_session(path, drop_controls=True)
    rep = resim(load(str(path)))
    assert rep.controls_missing > 100 and rep.inputs_applied == 0
    assert any("not in the log" in n for n in rep.notes)
    # degrees → radians of the recorded command may be an ulp off the pilot's value:
    # over 300 ticks of 40 ms that stays far below a millimetre
    assert rep.max_position_deviation_m < 1e-3 and rep.max_speed_deviation_mps < 1e-6


def test_a_v1_log_is_upgraded_and_resimulated(tmp_path):
    path = tmp_path / "v1.mcap"
    write_session(path, state_version=1)
    rep_read = ReadReport(str(path))
    states = [m for t, _, m in read_mcap(str(path), "sim/state", report=rep_read)]
    assert all(s.schema_version == 2 and s.control_seq == -1 for s in states)
    assert rep_read.upgraded[("sim/state", 1)] == len(states) and not rep_read.undecodable
    fl = load(str(path))
    assert any("upgraded from schema v1 to v2" in n for n in fl.notes())
    rep = resim(fl)
    assert rep.inputs_from_state > 50 and rep.max_position_deviation_m < 1e-3


def test_upgrade_table_chains_and_refuses_clearly():
    sc = load_scenario(SCENARIO)
    st = Simulation(sc).state_message()
    d = msgspec.to_builtins(st)
    for k in ("control_seq", "control_pilot_id"):
        d.pop(k)
    # a synthetic v0: the altitude under another name
    v0 = dict(d, schema_version=0, altitude_m=d.pop("alt_m"))
    payload = msgspec.json.encode(v0)

    def v0_to_v1(x):
        x["alt_m"] = x.pop("altitude_m")
        return x

    table = {**upgrade.UPGRADES, ("sim/state", 0): v0_to_v1}
    msg, old = upgrade.decode("sim/state", payload, table)
    assert old == 0 and msg == st
    with pytest.raises(M.MessageError, match="no upgrade from v0 to v1"):
        upgrade.decode("sim/state", payload)
    future = msgspec.json.encode(dict(msgspec.to_builtins(st), schema_version=3))
    with pytest.raises(M.MessageError, match="v3 is newer than this reentry reads"):
        upgrade.decode("sim/state", future)
    msg, old = upgrade.decode("sim/state", M.encode(st))
    assert old is None and msg == st


def test_a_log_from_the_future_is_refused_with_a_clear_message(tmp_path):
    path = tmp_path / "future.mcap"
    write_session(path, steps=20, state_version=7)
    rep = ReadReport(str(path))
    got = list(read_mcap(str(path), "sim/state", report=rep, warn=False))
    assert got == [] and rep.undecodable["sim/state"] == 21
    assert "v7 is newer than this reentry reads (v2)" in rep.refusals["sim/state"]
    with pytest.raises(LogError, match="no sim/state in the log.*v7 is newer"):
        resim(load(str(path)))


def test_resim_says_when_the_log_was_recorded_with_other_physics(tmp_path):
    """A log says which physics recorded it (the recorder's `versions`); resim names a
    mismatch, so that a difference after an upgrade is read as the model's change."""
    from flightlog.recorder import versions
    from simnode.sources import sources_digest

    ours = sources_digest()
    assert versions()["physics"] == ours and len(ours) == 16
    same, other, tampered = tmp_path / "same.mcap", tmp_path / "other.mcap", tmp_path / "t.mcap"
    write_session(same, steps=60, physics=ours)
    write_session(other, steps=60, physics="0123456789abcdef")
    rep = resim(load(str(same)))
    assert rep.exact and not any("physics" in n for n in rep.notes)
    rep = resim(load(str(other)))
    assert rep.exact  # same model in fact: the note says only what to read into a difference
    assert any("0123456789abcdef" in n and ours in n for n in rep.notes)

    # no hash in the log (an older recorder) and a difference: said too
    def tamper(ctl):
        if 20 <= ctl.seq <= 40 and ctl.bank_deg is not None:
            return msgspec.structs.replace(ctl, bank_deg=-ctl.bank_deg)
        return ctl

    write_session(tampered, steps=120, tamper=tamper)
    rep = resim(load(str(tampered)))
    assert not rep.exact and any("does not say which physics" in n for n in rep.notes)
