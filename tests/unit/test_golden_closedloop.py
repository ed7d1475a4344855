"""The closed-loop lock: guidance, the pilots and the sim flown together in
lockstep at 10 Hz (`reentry.closedloop`, which equals the bus bit for bit), with
every footprint guidance publishes. Every `sim/state`, `guidance/command`,
`guidance/footprint` and `pilot/control` is hashed, all fields but `compute_ms`.

Taken before guidance's results and memory were reorganised into named
dataclasses; a change of structure leaves these hashes as they are.
"""

import hashlib

import msgspec
import pytest

from reentry import closedloop
from simnode.scenario import load

GOLDEN = {
    ("etkin-glider-earth", "autopilot", "wingrove"): {
        "sim/state": "7867:634152272cfcf4369008790b140d988c",
        "guidance/command": "395:d4d60653a43db1a7de776a50e65055e4",
        "guidance/footprint": "40:cc17b2fef60b4a2e1f9f126514ae1aae",
        "pilot/control": "7866:2bcbf137bf01bad3aa57d98b37d6c6e8",
    },
    ("etkin-glider-earth", "autopilot", "predictor-corrector"): {
        "sim/state": "7465:50e5a148fe5898a0bd0f48d7aa760191",
        "guidance/command": "375:9e7da4c2f2785d85bdddb63714b86f96",
        "guidance/footprint": "38:5a2cacea0e6bf95ca5e9b712bc1ba970",
        "pilot/control": "7464:aa6fbf02a946909d8295ab4b5e0ea9e9",
    },
    ("lunar-return-capsule", "autopilot", "wingrove"): {
        "sim/state": "3015:636980c05d09161ac97032c7e13807ba",
        "guidance/command": "152:73c620b7025ce7d3a469d89a7eb6a7ef",
        "guidance/footprint": "16:772e3087b952beb2c0277abaf6b0005c",
        "pilot/control": "3014:65cc62301f8c284f0de9b21f612435e9",
    },
    ("lunar-return-capsule", "autopilot", "predictor-corrector"): {
        "sim/state": "3189:d65e10fa0e4e979534c2c8a55bd4d54a",
        "guidance/command": "161:2d8c00dbf3ff920d35b95ab84bdf5ad8",
        "guidance/footprint": "16:e050076a6cfa7a928d97dfe9e66b8aa6",
        "pilot/control": "3188:f5583070a3dc3cc6e413f588dc6d5eee",
    },
    ("lunar-return-capsule", "human-model", "wingrove"): {
        "sim/state": "3023:5113307dafd556e6b52affe0717d5c81",
        "guidance/command": "153:3d63b98efb457171dc5fdc04794d5ad5",
        "guidance/footprint": "16:7e76e6504152e060e026adeb6dc7722f",
        "pilot/control": "3022:f2cdbc0da2e9dbc4b533d7cfe6107b60",
    },
    ("earth-deorbit-glider", "autopilot", "wingrove"): {
        "sim/state": "19016:9a5ab8e0185810809205b59de382a1bb",
        "guidance/command": "952:727fc9e582d3fb8a0a6e35252919c200",
        "guidance/footprint": "96:0b473c49208f7f11426a37ccda9f13f6",
        "pilot/control": "19015:9d057d8c6e15ef79503f10f25d996a23",
    },
}

CASES = [
    ("etkin-glider-earth", "autopilot", "wingrove"),
    ("etkin-glider-earth", "autopilot", "predictor-corrector"),
    ("lunar-return-capsule", "autopilot", "wingrove"),
    ("lunar-return-capsule", "autopilot", "predictor-corrector"),
    ("lunar-return-capsule", "human-model", "wingrove"),
    ("earth-deorbit-glider", "autopilot", "wingrove"),
]


def _hashes(preset: str, pilot: str, mode: str) -> dict[str, str]:
    f = closedloop.fly(load(preset), pilot, mode=mode, rate_hz=10.0, footprints=True, keep=True)
    out = {}
    for topic in ("sim/state", "guidance/command", "guidance/footprint", "pilot/control"):
        h = hashlib.sha256()
        for m in f.messages.get(topic, []):
            d = msgspec.to_builtins(m)
            d.pop("compute_ms", None)
            h.update(msgspec.json.encode(d, order="sorted"))
        out[topic] = f"{len(f.messages.get(topic, []))}:{h.hexdigest()[:32]}"
    return out


@pytest.mark.parametrize("preset,pilot,mode", CASES)
def test_closed_loop_messages_unchanged(preset, pilot, mode):
    got = _hashes(preset, pilot, mode)
    assert got == GOLDEN[(preset, pilot, mode)], f"{preset} {pilot} {mode}: {got}"
