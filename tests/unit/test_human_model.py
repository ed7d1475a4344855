"""The human pilot model in the closed loop, in-process: the capsule flown with
`--pilot human-model` in lockstep at 10 Hz lands near its destination.

The loop is `reentry.closedloop.fly`, the bus's lockstep state for state (a command
every 2 s in the entry phase; seed 0 here and `reentry run lunar-return-capsule
--pilot human-model --clock lockstep --rate-hz 10` land on the same point to the
last digit).
"""

import pytest

from reentry.closedloop import fly as fly_closed_loop
from simnode.scenario import load

RATE_HZ = 10


def fly(name: str, pilot: str) -> dict:
    """One closed-loop flight of scenario `name`; the sim's summary."""
    return fly_closed_loop(load(name), pilot, rate_hz=RATE_HZ).summary


# Seeds 0, 4 and 7 missed by 54, 608 and 1,314 km (4 and 7 over the 10 g limit) when
# the model stepped a bank reversal through with the σ keys at 8°/s: 21 s, most of it
# near lift-up at the peak load. With the reversal key they land 0.50, 0.78 and
# 0.91 km off (seeds 0-19: p95 1.5 km, max 3.6 km).
@pytest.mark.parametrize("seed", [0, 4, 7])
def test_capsule_human_model_lands_within_5_km(seed):
    sm = fly("lunar-return-capsule", f"human-model:seed={seed}")
    assert sm["outcome"] == "landed"
    assert sm["miss_m"] < 5_000.0
    assert sm["limits_exceeded"] == {} and sm["peak_load_g"] < 10.0
