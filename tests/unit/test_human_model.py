"""The human pilot model in the closed loop, in-process: the capsule flown with
`--pilot human-model` in lockstep at 10 Hz lands near its destination.

The loop is the bus's in lockstep, state for state: the sim node's
`Simulation`, the guidance node's `Predictor` fed every state and `steer` with
its warm start every 20 steps (a command every 2 s) in the entry phase, the
`guidance/command` message of `command_message` delivered to the pilot, and
the pilot's answer to state k given to the sim before the tick that follows
it. (Seed 0 here and `reentry run lunar-return-capsule --pilot human-model
--clock lockstep --rate-hz 10` land on the same point to the last digit.)
"""

import pytest

from guidance_node.guidance import command_message
from guidance_node.predictor import Predictor
from guidance_node.results import SteeringMemory
from guidance_node.steering import steer
from pilot_node.registry import from_spec
from simnode.scenario import load
from simnode.sim.simulation import Simulation

RATE_HZ = 10
EVERY = 20  # as `reentry run` in lockstep at 10 Hz: a command every 2 s


def fly(name: str, pilot: str) -> dict:
    """One closed-loop flight of scenario `name`; the sim's summary."""
    sc = load(name).with_rate(RATE_HZ)
    sim, pred, p = Simulation(sc), Predictor(sc), from_spec(pilot, EVERY)
    last, memory = None, SteeringMemory()
    while True:
        st = sim.state_message()
        if st.phase == "ended":
            return sim.summary()
        pred.update(st)
        if st.phase == "entry" and not st.paused and st.step % EVERY == 0:
            s = steer(pred, st, sc.destination, start=last, memory=memory)
            if s.converged or s.reachable:
                last = (s.alpha_deg, s.bank_deg)
            p.on_message("guidance/command", command_message(s, st.step, st.t_ns))
        sim.command(*p.command(st))
        sim.tick()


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
