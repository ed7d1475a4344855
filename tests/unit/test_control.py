"""ControlGate: what the sim accepts from pilot/control (no bus needed)."""

import pytest

from contract import messages as M
from simnode.sim.control import ControlGate


def ctl(**kw):
    kw.setdefault("pilot_id", "p1")
    kw.setdefault("seq", 1)
    return M.encode(M.make(M.PilotControl, **kw))


@pytest.fixture
def gate():
    return ControlGate((10.0, 90.0), 80.0, authority="p1")


def test_accepts_and_keeps_the_latest(gate):
    assert gate.submit(ctl(seq=1, bank_deg=10.0)).accepted
    assert gate.submit(ctl(seq=2, bank_deg=20.0)).accepted
    assert gate.latest.bank_deg == 20.0 and gate.accepted == 2 and gate.rejected == 0


@pytest.mark.parametrize(
    "payload,reason",
    [
        (b"\x00\xff garbage", "malformed_json"),
        (b'{"schema_version": 1, "pilot_id": "p1", "seq": 1, "bank_deg": "left"}', "wrong_type"),
        (b'{"schema_version": 1, "pilot_id": "p1", "seq": 1, "bank_deg": 1e999}', "wrong_type"),
        (b'{"schema_version": 9, "pilot_id": "p1", "seq": 1}', "schema_version"),
        (b'{"schema_version": 1, "pilot_id": "p1"}', "wrong_type"),
        (b'{"schema_version": 1, "pilot_id": "p1", "seq": 1, "extra": 3}', "wrong_type"),
        (b"[" * 70000, "oversized"),
    ],
)
def test_rejects_garbage_with_a_reason(gate, payload, reason):
    d = gate.submit(payload)
    assert not d.accepted and d.reason == reason
    assert gate.rejected_by_reason[reason] == 1 and gate.latest is None


def test_rejects_without_authority_and_stale(gate):
    assert gate.submit(ctl(pilot_id="intruder", bank_deg=60.0)).reason == "no_authority"
    assert gate.submit(ctl(seq=5)).accepted
    assert gate.submit(ctl(seq=5, bank_deg=1.0)).reason == "stale_seq"
    assert gate.submit(ctl(seq=4)).reason == "stale_seq"
    assert gate.submit(ctl(seq=6, step=3), current_step=7).reason == "stale_step"
    gate.handover("p2")
    assert gate.submit(ctl(seq=7)).reason == "no_authority"
    assert gate.submit(ctl(pilot_id="p2", seq=1)).accepted
    assert ControlGate((0, 1), 1, None).submit(ctl()).reason == "no_authority"


def test_clamps_out_of_range_and_says_so(gate):
    d = gate.submit(ctl(alpha_deg=120.0, bank_deg=-95.0))
    assert d.accepted and d.reason == "clamped" and "alpha_deg 120" in d.detail
    assert gate.latest.alpha_deg == 90.0 and gate.latest.bank_deg == -80.0
    assert gate.clamped == 1


def test_real_time_takes_a_late_answer_and_refuses_one_from_the_future(gate):
    """Real time (late_ok): the sim ticks on while an answer travels, so an answer to an
    earlier step is the pilot's latest word; an answer to a step not yet published (after
    a reset: a state of the old path) is refused in every clock."""
    assert gate.submit(ctl(seq=1, step=3, bank_deg=5.0), current_step=7, late_ok=True).accepted
    d = gate.submit(ctl(seq=2, step=9), current_step=7, late_ok=True)
    assert not d.accepted and d.reason == "future_step"
    assert gate.submit(ctl(seq=3, step=3), current_step=7).reason == "stale_step"
    assert gate.latest.bank_deg == 5.0


def test_the_last_control_again_is_a_repeat_not_a_rejection(gate):
    """A pilot answers a state the sim says again (lockstep, unanswered for a second)
    with the same control: ignored, and not counted as refused; the same seq with other
    contents is still stale."""
    first = ctl(seq=3, step=0, bank_deg=10.0)
    assert gate.submit(first, current_step=0).accepted
    d = gate.submit(first, current_step=1)
    assert not d.accepted and d.reason == "repeat"
    assert gate.repeats == 1 and gate.rejected == 0 and gate.accepted == 1
    assert gate.submit(ctl(seq=3, step=0, bank_deg=11.0)).reason == "stale_seq"
    assert gate.submit(ctl(seq=4, step=1, bank_deg=12.0), current_step=1).accepted
    assert gate.submit(first).reason == "stale_seq"  # not the last one: old
