"""The results lock: the six presets flown open loop at their trim, at the sim's
0.01 s step and at guidance's 2 s step, to the end. The final state row and every
tracker (outcome, peaks, over-limit times, events' slots) are hashed bit for bit.

The hashes were taken before the layers, the node skeleton and the physics core
were reorganised; a change of structure must leave them as they are. A change of
the model changes them on purpose, and says so in its commit message.
"""

import dataclasses
import hashlib

import numpy as np
import pytest

from simnode.physics.layout import K_MATCH_ALT, K_MATCH_SPEED, K_MATCH_VR
from simnode.scenario import load, preset_names
from simnode.sim.simulation import Simulation

GOLDEN = {
    # (preset, step s): sha256 of the final x row and of the k (trackers) row, float64 bytes
    ("ballistic-plunge", 0.01): (
        "fb46525a9be63ea18de53f546a680d76214c4bd04793b0794a34c45f706408ea",
        "2e1111e5cbb8b3e0a31bc736da411241b85a932b68d9ee49e97bd5fef51330a1",
    ),
    ("ballistic-plunge", 2.0): (
        "0fdee5ae01e9be1fea0579106a3066d1a537146be3b5f83c246853db1b5e600d",
        "e13d59f8c6c0b2c2d24521b89d2e443a1a3e4b0c0335937832726c85d1de79a6",
    ),
    ("earth-deorbit-glider", 0.01): (
        "2ec47be83d21f23a6a05b5edaa652a48740307ce5bdc6a7db074fa9a29c669ed",
        "582ab26105720592276941fea2bc574bf2556a05529a8fc18c968d52b55c915e",
    ),
    ("earth-deorbit-glider", 2.0): (
        "344ad4b660fffccb2c939a57807644ca68eb88840e1438aaeda4293096da0933",
        "97dfd69043d5dde080f854736febf416d229469b500fb540328966888ea48ac8",
    ),
    ("etkin-glider-earth", 0.01): (
        "7466e00fa866ac3961eea8bf00fc83faf7d05945267566d5937c811d96833635",
        "d09d27a1f880ab7e9ae29bf068fe7bf3f520e374cf8155ffd299c68c6d1de0ce",
    ),
    ("etkin-glider-earth", 2.0): (
        "a7c35f671303f7e7d9bb2acf4387126e13250361cc2f3a3e8bea637a41cf3ed5",
        "d82aa383cedb6ceef31283f0f3ba67c8a1e67ef1f0994ec98a260de10176774e",
    ),
    ("lunar-return-capsule", 0.01): (
        "4d5c0ab564c2f3d9d5d7da36a983d4ef5cb8981def2ee06a3e662243faba1ed2",
        "ff9251869ca3e53d986ad5061ba03e0b7106e08d34b3302c2c2abd0ecd1faa10",
    ),
    ("lunar-return-capsule", 2.0): (
        "28a31fe19c4619943a348482a3feaa38af941005b58acf7fc9078bc97235be1c",
        "b2b75ae842e0ae11e9ad47ee9902e9656eb89886793427aefce1a2323b0f4d0e",
    ),
    ("mars-etkin-glider", 0.01): (
        "16bbbd95b9088e51b27edea899f26cedac1ccf0354447116321d70cc72080a2e",
        "c4d74e66350ca3bb1f74d9c27db30d12b67b9cf1d08bdbd9bca124a7e57a9573",
    ),
    ("mars-etkin-glider", 2.0): (
        "647383233e0d72fb03009ca032adc392b4d624a26d84aebeb7de44be734ce164",
        "7d800a034da95b1d4e0de2232a19115d090583acb723164a07cf10211df10e01",
    ),
    ("utia-transition", 0.01): (
        "b63abc8284116857730507751fd6b91999116f198e3f5313547fbbd0e75fdaf2",
        "aa968127f247824eedae4a9afa55881ad0cca1140546a27965fab32774901894",
    ),
    ("utia-transition", 2.0): (
        "e6cad12ab558c696be565607cf5302414c15710983adaf963b29455e8fb51ef7",
        "146936a9281bc5b266d7427fea41736d528d21f499d660e4d7fb539b452f48af",
    ),
}


# the trackers the lock was taken with; those appended since (the match point's
# altitude, speed and radial speed) are checked apart, below
NK_LOCKED = 31


def _final(preset: str, dt_s: float) -> tuple[str, str]:
    sc = load(preset)
    sc = dataclasses.replace(sc, dt_s=dt_s, substeps=1, rate_hz=1.0 / dt_s)
    sim = Simulation(sc)
    for _ in range(10_000_000):
        if sim.done:
            break
        sim.tick()
    assert sim.done, f"{preset} at {dt_s} s did not end"
    x = np.ascontiguousarray(sim.x, dtype=np.float64)
    k = np.ascontiguousarray(sim.k[:NK_LOCKED], dtype=np.float64)
    return hashlib.sha256(x.tobytes()).hexdigest(), hashlib.sha256(k.tobytes()).hexdigest()


CASES = [(p, dt) for p in sorted(preset_names()) for dt in (0.01, 2.0)]


def test_every_preset_is_locked():
    assert sorted({p for p, _ in GOLDEN}) == sorted(preset_names()), (
        "a preset was added or removed: lock it here"
    )


@pytest.mark.parametrize("preset,dt_s", CASES)
def test_final_state_and_trackers_unchanged(preset, dt_s):
    x_hash, k_hash = _final(preset, dt_s)
    want = GOLDEN[(preset, dt_s)]
    assert (x_hash, k_hash) == want, (
        f"{preset} at a {dt_s} s step: the final state or trackers changed "
        f"(x {x_hash[:12]} k {k_hash[:12]}, locked x {want[0][:12]} k {want[1][:12]})"
    )


@pytest.mark.parametrize("preset", sorted(preset_names()))
def test_the_match_point_trackers_are_set_only_where_the_body_goes_there(preset):
    sc = load(preset)
    sim = Simulation(sc)
    while not sim.done:
        sim.tick()
    match = sim.k[[K_MATCH_ALT, K_MATCH_SPEED, K_MATCH_VR]]
    db = sc.model.vehicle.drag_body
    if db is not None and db.jettison != "command":
        assert match[0] > 0.0 and match[1] > 0.0
    else:
        assert np.all(match == 0.0)
