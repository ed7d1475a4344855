"""The closed-loop lock: guidance, the pilots and the sim flown together in
lockstep at 10 Hz (`reentry.closedloop`, which equals the bus bit for bit), with
every footprint guidance publishes. Every `sim/state`, `guidance/command`,
`guidance/footprint` and `pilot/control` is locked, all fields but `compute_ms`,
in tests/golden/closedloop/ (`tests.locks`: a failure names the topic, the first
message that differs, the fields, both values and the difference).

The lock is exact, with no tolerance, on any x86-64 host: the code these flights
run gives the same bits whatever the CPU's SIMD features (docs/any-host.md;
tests/unit/test_any_host.py checks the code for numpy's CPU-dispatched math and
runs this lock with numpy's AVX-512 loops, OpenBLAS's kernels and numba's target
CPU changed). A change that means to change a flight retakes its lock with the
reason in the commit message (`python -m tests.unit.test_golden_closedloop --retake`).
"""

import sys
from pathlib import Path

import pytest

from reentry import closedloop
from simnode.scenario import load
from tests import locks

LOCKS = Path(__file__).resolve().parents[1] / "golden" / "closedloop"

CASES = [
    ("etkin-glider-earth", "autopilot", "wingrove"),
    ("etkin-glider-earth", "autopilot", "predictor-corrector"),
    ("lunar-return-capsule", "autopilot", "wingrove"),
    ("lunar-return-capsule", "autopilot", "predictor-corrector"),
    ("lunar-return-capsule", "human-model", "wingrove"),
    ("earth-deorbit-glider", "autopilot", "wingrove"),
]


def lock_path(preset: str, pilot: str, mode: str) -> Path:
    return LOCKS / f"{preset}.{pilot}.{mode}.msgpack.xz"


def flight_messages(preset: str, pilot: str, mode: str) -> dict[str, list]:
    f = closedloop.fly(load(preset), pilot, mode=mode, rate_hz=10.0, footprints=True, keep=True)
    topics = ("sim/state", "guidance/command", "guidance/footprint", "pilot/control")
    return {t: f.messages.get(t, []) for t in topics}


@pytest.mark.parametrize("preset,pilot,mode", CASES)
def test_closed_loop_messages_unchanged(preset, pilot, mode):
    got = locks.differences(
        locks.load(lock_path(preset, pilot, mode)), flight_messages(preset, pilot, mode)
    )
    assert not got, f"{preset} {pilot} {mode}:\n" + "\n".join(got)


def _retake() -> None:
    for case in CASES:
        path = lock_path(*case)
        locks.save(path, locks.take(flight_messages(*case)))
        print(f"{path.name}: {path.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__" and "--retake" in sys.argv:
    _retake()
