"""Browser station benchmark: what the server spends on one tab's frame.

The station sends each tab a frame at 15 Hz (`station.FRAME_HZ`), built from the tab's
link (`webview.TabView.frame`) and encoded as JSON; a new footprint (4 Hz in real time)
adds its projection into the track frame (`webview.footprint_view`) and the ground
track. Timed, best of repeats, on the real guidance footprint of etkin-glider-earth a
minute into the flight (9 α × 13 σ, as the guidance node publishes it) and real
states, half a second of flight apart:

1. an instruments frame (no new footprint): TabView.frame + json.dumps;
2. a frame with a new footprint: the same, plus the projection and the ground track;
3. the bytes of each.

Baseline, same run: decoding one sim/state (what each tab's link does 50 times a
second). The ratio that matters is a tab's frames per second of one core: at 15 Hz,
an instruments frame must cost well under the 66.7 ms of a frame for many tabs to
fit. Target: an instruments frame < 1 ms (a core then serves 60 tabs at 15 Hz).
"""

from __future__ import annotations

import json

from bench.common import Row, machine_line, per_call_ms, print_table
from contract import messages as M
from guidance_node.footprint import footprint
from guidance_node.guidance import footprint_message
from guidance_node.predictor import Predictor
from pilot_console import display as D
from pilot_console import station
from pilot_console import webview as W
from simnode.scenario import load
from simnode.sim.simulation import Simulation

FRAME_TARGET_MS = 1.0


class _Link:
    """A tab's link as the view reads it: its settings, no bus (the bench times the
    frames, not zenoh)."""

    session, pilot_id, autopilot_id = "bench", "pilot-1", "autopilot"
    observer, guidance_expected, holder, holds = False, True, "pilot-1", True


def main() -> None:
    sc = load("etkin-glider-earth")
    sim = Simulation(sc)
    for _ in range(50 * 60):
        sim.tick()
    st = sim.state_message()
    states = []
    for _ in range(64):
        for _ in range(25):
            sim.tick()
        states.append(sim.state_message())
    fp = footprint_message(footprint(Predictor(sc)), st.step, st.t_ns)
    fps = [M.decode("guidance/footprint", M.encode(fp)) for _ in range(8)]  # distinct objects
    limits = D.Limits.of(sc)
    snap = {
        "state": st,
        "status": None,
        "footprint": fp,
        "command": None,
        "holder": "pilot-1",
        "outcome": None,
        "note": "",
        "limits": limits,
        "info": None,
        "load_time": D.NearLimit(limits.load_g),
        "stray": D.StrayWatch(),
        "version": 0,
        "state_age_s": 0.01,
        "command_age_s": 0.5,
        "events": [],
        "sim_gone": False,
    }
    view = W.TabView(_Link())
    k = [0]

    def frame(new_footprint: bool) -> str:
        k[0] += 1
        snap["state"] = states[k[0] % len(states)]
        if new_footprint:
            snap["footprint"] = fps[k[0] % len(fps)]
        return json.dumps(view.frame(snap), allow_nan=False)

    payload = M.encode(st)
    rows: list[Row] = []
    decode_us = per_call_ms(lambda: M.decode("sim/state", payload), 20000) * 1e3
    rows.append(Row("decode one sim/state (baseline)", decode_us, "µs", "baseline"))
    frame(True)
    ms = per_call_ms(lambda: frame(False), 2000)
    budget_ms = 1000.0 / station.FRAME_HZ
    rows.append(
        Row(
            "instruments frame (frame + JSON)",
            ms,
            "ms",
            f"{ms * 1e3 / decode_us:.0f}× decode; one core: {budget_ms / ms:.0f} tabs at 15 Hz",
            f"< {FRAME_TARGET_MS:g} ms",
            ms < FRAME_TARGET_MS,
        )
    )
    ms_fp = per_call_ms(lambda: frame(True), 200)
    rows.append(
        Row("frame with a new footprint", ms_fp, "ms", f"{ms_fp * 1e3 / decode_us:.0f}× decode")
    )
    rows.append(Row("instruments frame, size", len(frame(False)) / 1e3, "kB"))
    rows.append(Row("frame with a footprint, size", len(frame(True)) / 1e3, "kB"))
    print_table("browser station frames", rows, [machine_line()])
