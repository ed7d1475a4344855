"""The wire contract refuses every class of hostile payload, for every topic,
with the reason the class calls for (reentry.fuzz generates them)."""

import numpy as np
import pytest

from contract import messages as M
from reentry import fuzz


@pytest.mark.parametrize("topic", list(M.TOPICS))
def test_every_hostile_class_is_refused_with_its_reason(topic):
    rng = np.random.default_rng(1)
    for cls in fuzz.CLASSES:
        for _ in range(40):
            _, payload = fuzz.hostile(topic, rng, cls)
            with pytest.raises(M.MessageError) as e:
                M.decode(topic, payload)
            assert e.value.reason in fuzz.EXPECTED_REASONS[cls], (cls, payload[:200], e.value)


def test_the_plan_covers_every_topic_and_class():
    items = fuzz.plan(200, seed=3)
    topics = {t for t, _, _ in items}
    assert set(M.TOPICS) <= topics
    classes = {c for _, c, _ in items}
    assert set(fuzz.CLASSES) | {"no_authority", "other_session"} == classes


def test_valid_messages_still_pass_the_bounds():
    """The bounds refuse nonsense, not flight: a state of a real run decodes."""
    from simnode.scenario import load
    from simnode.sim.simulation import Simulation

    for name in (
        "etkin-glider-earth",
        "lunar-return-capsule",
        "mars-etkin-glider",
        "utia-transition",
        "ballistic-plunge",
    ):
        sim = Simulation(load(name))
        for _ in range(200):
            sim.tick()
            M.decode("sim/state", M.encode(sim.state_message(False)))


@pytest.mark.parametrize(
    "field,value,reason",
    [
        ("lat_deg", 91.0, "out_of_range"),
        ("lon_deg", -400.0, "out_of_range"),
        ("alt_m", 1e300, "out_of_range"),
        ("step", -2, "out_of_range"),
        ("t_ns", 2**63, "out_of_range"),
        ("bank_deg", 721.0, "out_of_range"),
    ],
)
def test_out_of_range_values_are_named(field, value, reason):
    import json

    d = fuzz.sample("sim/state")
    d[field] = value
    with pytest.raises(M.MessageError) as e:
        M.decode("sim/state", json.dumps(d).encode())
    assert e.value.reason == reason and field in str(e.value)
