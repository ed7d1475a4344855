"""The human pilot model in the loop over the bus: `reentry run --pilot human-model`
(lockstep, so the run is repeatable) lands the glider on its destination, with
the model's finite rates visible in the logged controls."""

import json
import subprocess

from flightlog.reader import read_mcap
from tests.conftest import BIN


def test_human_model_flies_guidance_to_the_destination(tmp_path):
    mcap = tmp_path / "h.mcap"
    r = subprocess.run(
        [
            BIN,
            "run",
            "etkin-glider-earth",
            "--clock",
            "lockstep",
            "--rate-hz",
            "10",
            "--pilot",
            "human-model:reaction_s=0.5,seed=7",
            "--mcap",
            str(mcap),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    # a person is less exact than the autopilot (measured: autopilot 2 m, this model
    # 31 m at seed 0): 5 km is a landing on the destination, far inside the footprint
    assert s["outcome"] == "landed" and s["miss_m"] < 5000.0
    assert s["limits_exceeded"] == {} and s["status"]["controls_rejected"] == 0
    ctl = [m for _, _, m in read_mcap(str(mcap), "pilot/control")]
    assert ctl and {m.source for m in ctl} <= {"human-model", "human-model:holding"}
    flown = [(m.alpha_deg, m.bank_deg) for m in ctl if m.alpha_deg is not None]
    # finite rate: α at most 3°/s, σ at most 8°/s, at 10 Hz (the model's defaults)
    assert max(abs(b[0] - a[0]) for a, b in zip(flown, flown[1:])) <= 0.3 + 1e-9
    assert max(abs(b[1] - a[1]) for a, b in zip(flown, flown[1:])) <= 0.8 + 1e-9
    # it moved: the controls are not a constant trim
    assert len({round(b, 6) for _, b in flown}) > 50
