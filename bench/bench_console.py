"""Console benchmark: what one redraw costs, against the frame it must fit in.

The console redraws at 15 Hz (`ConsoleApp.REDRAW_HZ`) from the latest
messages, whatever the state rate. Timed, best of repeats, on the real
guidance footprint of etkin-glider-earth at its start (9 α × 13 σ, from
`guidance_node.footprint`, as the guidance node publishes it):

1. `display.footprint_cells` (+ the runs of styled cells) at the 80 × 24
   map (44 × 17) and at a 200 × 60 terminal's (164 × 53);
2. `display.instrument_lines` + `display.warnings`;
3. a whole `ConsoleApp.redraw()` inside textual's headless `run_test`
   (the widgets updated and the screen composited), at 80 × 24 and 200 × 60,
   a new state at each (half a second of flight apart: new numbers, a moved
   map); unchanged widgets (legend, header) are not redrawn.

4. Key to sim: a real sim node process (real time, 50 Hz) and the console
   headless in this process, on loopback zenoh: the time from the key's
   action (↑ handled: the new command handed to the bus) to the console
   receiving the first sim/state whose α command is the new one
   (pilot/control → sim, applied at its next tick → sim/state → console), 40
   presses. (textual's own key dispatch is not in it: run_test's press() adds
   settling pauses of its own.)

Baseline, same run: decoding one sim/state (what the console does 50 times a
second). The ratio that matters is a redraw over the frame budget
(1 / 15 Hz = 66.7 ms). Target: a redraw at 80 × 24 < 10 ms (15 % of the
budget; leaves the core to the other nodes on a 2-core machine). Key to sim:
against the sim's tick (20 ms: a command applies from the next tick, so about
half a tick plus two bus hops is the floor); target p95 < 3 ticks (60 ms).
"""

from __future__ import annotations

import asyncio
import time

from bench.common import Row, machine_line, per_call_ms, print_table
from contract import messages as M
from guidance_node.footprint import footprint
from guidance_node.guidance import footprint_message
from guidance_node.predictor import Predictor
from pilot_console import display as D
from simnode.scenario import load
from simnode.sim.simulation import Simulation

REDRAW_TARGET_MS = 10.0
FRAME_MS = 1000.0 / 15.0


class _Link:
    """The console's link seen from the app: the latest messages, no bus
    (the bench times drawing, not zenoh)."""

    def __init__(self, snap, limits, states):
        self.snap = snap
        self.states = states
        self.stick = None
        self.limits = limits
        self.session, self.pilot_id, self.autopilot_id = "bench", "pilot-1", "autopilot"
        self.observer, self.guidance_expected, self.holder = False, True, "pilot-1"
        self.holds = True

    def snapshot(self):
        # a new state every call (as at 50 Hz): every redraw has new numbers and a moved map
        self.snap["version"] += 1
        self.snap["state"] = self.states[self.snap["version"] % len(self.states)]
        return self.snap


def main() -> None:
    sc = load("etkin-glider-earth")
    sim = Simulation(sc)
    for _ in range(50 * 60):  # a minute into the flight
        sim.tick()
    st = sim.state_message()
    states = []
    for _ in range(64):  # the next 64 × 0.5 s, for the redraws
        for _ in range(25):
            sim.tick()
        states.append(sim.state_message())
    fp = footprint_message(footprint(Predictor(sc)), st.step, st.t_ns)
    limits = D.Limits.of(sc)
    payload = M.encode(st)
    rows: list[Row] = []
    decode_us = per_call_ms(lambda: M.decode("sim/state", payload), 20000) * 1e3
    rows.append(Row("decode one sim/state (baseline)", decode_us, "µs", "baseline"))
    for w, h in ((44, 17), (164, 53)):
        ms = per_call_ms(lambda: D.footprint_cells(fp, st, w, h, limits.radius_m).cells.rows(), 50)
        rows.append(
            Row(
                f"footprint map {w}×{h}",
                ms,
                "ms",
                f"{ms * 1e3 / decode_us:.0f}× decode, {ms / FRAME_MS:.1%} of a frame",
            )
        )
    nl = D.NearLimit(limits.load_g)
    ms = per_call_ms(
        lambda: (
            D.instrument_lines(st, limits, None, nl),
            D.warnings(D.Situation(state=st, footprint=fp), limits),
        ),
        2000,
    )
    rows.append(Row("instruments + warnings", ms, "ms", f"{ms * 1e3 / decode_us:.0f}× decode"))

    from pilot_console.app import ConsoleApp

    for size in ((80, 24), (200, 60)):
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
            "load_time": nl,
            "version": 0,
            "state_age_s": 0.01,
            "command_age_s": 0.5,
            "events": [],
            "sim_gone": False,
        }
        app = ConsoleApp(_Link(snap, limits, states))
        app.REDRAW_HZ = 0.001  # the timer stays out of the way: we call it

        async def measure():
            async with app.run_test(size=size) as pilot:
                await pilot.pause(0.2)
                times = []
                for _ in range(60):
                    t0 = time.perf_counter()
                    app.redraw()
                    await pilot.pause(0)  # let textual composite and write the frame
                    times.append(time.perf_counter() - t0)
                return sorted(times)

        times = asyncio.run(measure())
        p50 = times[len(times) // 2] * 1e3
        target = size == (80, 24)
        rows.append(
            Row(
                f"whole redraw {size[0]}×{size[1]} (p50)",
                p50,
                "ms",
                f"{p50 / FRAME_MS:.1%} of a 15 Hz frame",
                f"< {REDRAW_TARGET_MS:g} ms" if target else "",
                p50 < REDRAW_TARGET_MS if target else None,
            )
        )
    rows += _key_to_sim()
    print_table("console redraw", rows, [machine_line()])


def _key_to_sim() -> list[Row]:
    import subprocess
    import sys
    import uuid

    from contract import bus
    from pilot_console.app import ConsoleApp
    from pilot_console.link import ConsoleLink

    session, ep = f"bench-{uuid.uuid4().hex[:6]}", bus.free_tcp_endpoint()
    sim = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "simnode.sim",
            "etkin-glider-earth",
            "--session",
            session,
            "--listen",
            ep,
            "--authority",
            "pilot-1",
            "--wait-for",
            "pilot/pilot-1",
            "--pilot-timeout-s",
            "30",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    link = ConsoleLink(session, "pilot-1", connect=[ep], guidance_expected=False)
    app = ConsoleApp(link)

    async def measure():
        async with app.run_test(size=(80, 24)) as pilot:
            deadline = time.monotonic() + 30
            while not (link.holds and link.stick.engaged) and time.monotonic() < deadline:
                await asyncio.sleep(0.02)
            sent = []
            changed = link.control_changed

            def timed():  # when the key's action hands the command to the bus
                sent.append(time.perf_counter())
                changed()

            link.control_changed = timed
            out = []
            for _ in range(40):
                want = link.stick.command()[0] + link.stick.alpha_step
                n = len(sent)
                # run_test's press() adds its own settling pauses; time from the action
                asyncio.ensure_future(pilot.press("up"))
                while abs(link.state.alpha_cmd_deg - want) > 1e-6 or len(sent) == n:
                    await asyncio.sleep(0.0005)
                    if sent and time.perf_counter() - sent[-1] > 5:
                        raise TimeoutError("the sim did not take the key's command in 5 s")
                out.append(time.perf_counter() - sent[n])
                await asyncio.sleep(0.15)
            return sorted(out)

    try:
        lat = asyncio.run(measure())
    finally:
        link.close()
        sim.terminate()
        sim.wait(10)
    tick_ms = 20.0
    p50, p95 = lat[len(lat) // 2] * 1e3, lat[int(len(lat) * 0.95)] * 1e3
    return [
        Row("sim tick (baseline)", tick_ms, "ms", "baseline"),
        Row("key → sim → console, p50", p50, "ms", f"{p50 / tick_ms:.2f} ticks"),
        Row(
            "key → sim → console, p95",
            p95,
            "ms",
            f"{p95 / tick_ms:.2f} ticks",
            f"< {3 * tick_ms:g} ms",
            p95 < 3 * tick_ms,
        ),
    ]


if __name__ == "__main__":
    main()
