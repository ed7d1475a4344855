"""The results locks' report (tests/locks.py): a failure names the topic, the first
message that differs, the field, both values and the difference."""

import math

from tests import locks


def _flight(n=40, drift_from=None, drift=1e-9):
    states = [
        {"step": i, "t_ns": i * 100_000_000, "alt_m": 1e5 - i, "nan": math.nan, "phase": "entry"}
        for i in range(n)
    ]
    if drift_from is not None:
        for s in states[drift_from:]:
            s["alt_m"] += drift * (s["step"] - drift_from + 1)
    commands = [{"t_ns": i * 10**9, "bank_deg": [10.0, 20.0, float(i)]} for i in range(n // 10)]
    return {"sim/state": states, "guidance/command": commands}


def test_an_equal_flight_has_no_differences_nan_included():
    assert locks.differences(locks.take(_flight()), _flight()) == []


def test_a_flight_that_drifts_names_the_first_message_and_the_field():
    got = locks.differences(locks.take(_flight()), _flight(drift_from=13))
    assert len(got) == 1, got
    line = got[0]
    assert line.startswith("sim/state: 40 messages, the lock 40; message #13 (t = 1.3 s)")
    assert "kept message #20 (t = 2.0 s)" in line  # the dense topic keeps one in ten
    want = 1e5 - 20
    got_alt = want + 1e-9 * 8
    assert f"alt_m: got {got_alt!r}, the lock {want!r}, difference {got_alt - want:+.3g}" in line
    assert "phase" not in line and "nan" not in line


def test_a_single_message_changed_is_found_by_its_digest():
    want = _flight()
    got = _flight()
    got["sim/state"][7]["phase"] = "ended"
    (line,) = locks.differences(locks.take(want), got)
    assert "message #7 (t = 0.7 s) is the first that differs" in line
    assert "no kept message from there on differs" in line


def test_a_sparse_topic_names_the_element_of_a_list():
    want, got = _flight(), _flight()
    got["guidance/command"][2]["bank_deg"][1] = 20.5
    (line,) = locks.differences(locks.take(want), got)
    assert "guidance/command: 4 messages, the lock 4; message #2 (t = 2.0 s)" in line
    assert "bank_deg[1]: got 20.5, the lock 20.0, difference +0.5" in line


def test_a_shorter_flight_says_how_many_agree():
    (line,) = locks.differences(
        locks.take(_flight()), _flight(n=35) | {"guidance/command": _flight()["guidance/command"]}
    )
    assert line == "sim/state: 35 messages, the lock 40; the first 35 agree"


def test_a_lock_survives_its_file(tmp_path):
    f = tmp_path / "x.msgpack.xz"
    locks.save(f, locks.take(_flight()))
    assert locks.differences(locks.load(f), _flight()) == []
