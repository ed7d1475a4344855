"""Who may fly and command the sim (simnode.sim.control.Authority), no bus."""

import pytest

from simnode.sim.control import Authority


def test_holder_and_operator_command_others_do_not():
    a = Authority("p1")
    a.joined("p1")
    assert a.may_command("p1", "pause") and a.may_command("operator", "reset")
    assert not a.may_command("p2", "pause")
    assert not a.may_command("p2", "handover", "p2")  # held by a live pilot: not free


def test_autopilot_on_and_off_is_a_handover_both_ways():
    a = Authority("p1", "ap", "autopilot")
    a.joined("p1"), a.joined("ap")
    assert a.handover("p1", "ap") and a.holder == "ap" and a.delegator == "p1"
    assert a.may_command("p1", "handover", "p1")  # p1 may switch it off again
    assert not a.may_command("p2", "handover", "p2")  # not free: flown for p1
    assert a.handover("p1", "p1") and a.holder == "p1" and a.delegator is None


def test_holder_lost_goes_to_the_autopilot_and_is_then_free():
    a = Authority("p1", "ap", "autopilot")
    for p in ("p1", "p2", "ap"):
        a.joined(p)
    assert a.lost("p1") and a.holder == "ap" and a.unclaimed
    assert a.may_command("p2", "handover", "p2")  # any live pilot may claim it
    assert not a.may_command("p2", "handover", "p3")  # but only for itself
    assert a.handover("p2", "p2") and a.holder == "p2"
    assert not a.lost("p3")  # someone else leaving: no change


def test_hold_keeps_the_lost_holder_and_frees_control():
    a = Authority("p1", "ap", "hold")
    a.joined("p1"), a.joined("p2")
    assert not a.lost("p1") and a.holder == "p1"  # its last command holds
    assert a.unclaimed and a.may_command("p2", "handover", "p2")
    a.joined("p1")  # back again: it still holds
    assert not a.unclaimed


def test_delegator_leaving_frees_the_autopilot():
    a = Authority("p1", "ap", "autopilot")
    a.joined("p1"), a.joined("ap"), a.joined("p2")
    a.handover("p1", "ap")
    assert not a.lost("p1") and a.holder == "ap" and a.unclaimed


def test_bad_setup_is_refused():
    with pytest.raises(ValueError, match="expected hold or autopilot"):
        Authority("p1", "ap", "crash")
    with pytest.raises(ValueError, match="needs an autopilot id"):
        Authority("p1", None, "autopilot")
