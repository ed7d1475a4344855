"""The soak in its short form (`make soak` is the 30-minute one):
60 s real time at 100 Hz with guidance, autopilot and recorder as processes.
Memory growth after warm-up < 10 % per node, every late tick counted, nothing
missing from the MCAP (reentry.soak judges; here each judgement is asserted)."""

import json
import subprocess

from tests.conftest import BIN


def test_soak_60_s(tmp_path):
    r = subprocess.run(
        [
            BIN,
            "soak",
            "--scenario",
            "etkin-glider-earth",
            "--seconds",
            "60",
            "--out",
            str(tmp_path),
            "--png",
            str(tmp_path / "mem.png"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    rep = json.loads(r.stdout.strip().splitlines()[-1])
    assert r.returncode == 0, (rep["failures"], r.stderr[-2000:])
    assert rep["pass"] and not rep["failures"]
    assert set(rep["memory"]) == {"sim", "recorder", "guidance", "pilot"}
    assert all(g["growth"] < 0.10 for g in rep["memory"].values()), rep["memory"]
    log = rep["log"]
    assert log["complete"] and log["steps_missing"] == 0 and log["steps_duplicated"] == 0
    assert log["first_step"] == 0 and log["last_step"] == rep["sim"]["step"]
    # 60 s at 100 Hz: the deadline clock loses no tick (±1 s of start/stop slack)
    assert abs(log["states"] - 6000) <= 100, log["states"]
    assert log["status_intervals_inconsistent"] == 0
    assert log["status_messages"] >= 55 and log["status_gap_max_s"] < 2.0
    assert 0.98 < rep["sim"]["real_time_factor"] < 1.02
    assert (tmp_path / "mem.png").stat().st_size > 10_000
