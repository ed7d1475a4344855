"""The console headless (textual `App.run_test`) on a real sim process over zenoh:
key presses change the published control, bus updates change the display, and
the control-authority rules hold (observer, rejection, autopilot hand-over both
ways and bumpless, hand-over to a second console, holder leaving)."""

import asyncio
import time

import pytest

from contract import messages as M
from pilot_console.app import ConsoleApp
from pilot_console.link import ConsoleLink
from tests.system.conftest import Observer
from tests.unit.test_console_display import footprint
from tests.unit.test_console_pilots import guidance

TIMEOUT_S = 20.0  # generous: a noisy 2-core machine


async def until(pred, timeout=TIMEOUT_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        await asyncio.sleep(0.02)
    return False


def near(a, b):
    """The sim stores angles in radians: a command comes back within rounding."""
    return abs(a - b) < 1e-9


def controls(obs, pilot_id):
    return [m for _, m in obs.of("pilot/control") if m is not None and m.pilot_id == pilot_id]


def text_of(app, widget_id):
    return app.query_one(f"#{widget_id}").content.plain


def _sim(procs, session, ep, *extra):
    return procs(
        "simnode.sim",
        "etkin-glider-earth",
        "--session",
        session,
        "--listen",
        ep,
        "--authority",
        "pilot-1",
        "--pilot-timeout-s",
        "30",
        *extra,
    )


def _run(scenario, sim, obs, *links):
    """Run the test's coroutine, stop the sim (it must exit cleanly), close the peers."""
    try:
        asyncio.run(scenario())
        obs.put("sim/command", M.make(M.SimCommand, action="stop", pilot_id="operator"))
        assert sim.wait(20) == 0, sim.err
    finally:
        for link in links:
            link.close()
        obs.close()


def test_keys_change_the_control_and_bus_updates_the_display(procs, session_net):
    session, ep = session_net
    obs = Observer(session, ep)
    sim = _sim(procs, session, ep, "--wait-for", "observer,pilot/pilot-1")
    link = ConsoleLink(session, "pilot-1", connect=[ep], guidance_expected=False)
    app = ConsoleApp(link)

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            assert await until(
                lambda: link.holds and link.state is not None and link.info is not None
            )
            assert await until(lambda: controls(obs, "pilot-1"))
            await pilot.pause(0.2)
            header, inst = text_of(app, "header"), text_of(app, "instruments")
            assert "PILOT" in header and "etkin-glider-earth" in header
            assert "ALT" in inst and "mph" in inst and "LOAD" in inst
            a0, b0 = link.state.alpha_cmd_deg, link.state.bank_cmd_deg

            # ↑ four times: α +2° (0.5° a step); → three times: σ +6°; r: σ reversed
            for key in ("up",) * 4 + ("right",) * 3:
                await pilot.press(key)
            assert await until(
                lambda: (
                    controls(obs, "pilot-1")[-1].alpha_deg == a0 + 2.0
                    and controls(obs, "pilot-1")[-1].bank_deg == b0 + 6.0
                )
            )
            # the sim flies it: its α / σ commands follow
            assert await until(lambda: near(obs.of("sim/state")[-1][1].alpha_cmd_deg, a0 + 2.0))
            await pilot.press("r")
            assert await until(lambda: controls(obs, "pilot-1")[-1].bank_deg == -(b0 + 6.0))
            await pilot.press("j")
            assert await until(lambda: controls(obs, "pilot-1")[-1].jettison)
            last = controls(obs, "pilot-1")[-1]
            assert last.step == -1 and last.source == "console"
            seqs = [m.seq for m in controls(obs, "pilot-1")]
            assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)

            # guidance on the bus → the map shows the destination, the instruments the trim
            st = obs.of("sim/state")[-1][1]
            fp = footprint()
            fp.landing_lon_deg[:] = [st.lon_deg + (v - 10.0) for v in fp.landing_lon_deg]
            fp.boundary[:] = [(la, st.lon_deg + lo - 10.0) for la, lo in fp.boundary]
            fp.destination_lon_deg = st.lon_deg + 10.0
            fp.current_lon_deg = st.lon_deg + 10.0
            obs.put("guidance/footprint", fp)
            obs.put("guidance/command", guidance(st.step, 47.5, -12.5))
            assert await until(
                lambda: "X" in text_of(app, "map") and "rec  47.5" in text_of(app, "instruments")
            )
            assert "+" in text_of(app, "map") and "km" in text_of(app, "caption")

            # p pauses, p resumes (the sim's own state says so)
            await pilot.press("p")
            assert await until(lambda: obs.of("sim/state")[-1][1].paused)
            assert await until(lambda: "PAUSED" in text_of(app, "warnings"))
            await pilot.press("p")
            assert await until(lambda: not obs.of("sim/state")[-1][1].paused)

            # R resets: the sim starts over at the scenario's trim, and the console flies
            # on from there (its stick re-engages on the reset state, no jump back)
            t_before = obs.of("sim/state")[-1][1].t_ns
            await pilot.press("R")
            assert await until(lambda: obs.of("sim/state")[-1][1].t_ns < t_before // 2)
            assert await until(lambda: link.stick.command()[:2] == (a0, b0))
            assert await until(lambda: controls(obs, "pilot-1")[-1].alpha_deg == a0)
            await pilot.press("up")
            assert await until(lambda: near(obs.of("sim/state")[-1][1].alpha_cmd_deg, a0 + 0.5))

            # a joystick, when there is one, flies through the same stick: here a stand-in
            # for the evdev reader (tests/unit covers that) giving +1° of α and a reversal
            class Pad:
                moves = [(1.0, 0.0, ["reverse"])]

                def poll(self, dt_s):
                    return self.moves.pop() if self.moves else (0.0, 0.0, [])

            await pilot.press("right")
            await pilot.press("right")
            a1, b1 = link.stick.command()[:2]
            assert b1 == pytest.approx(4.0)
            app.joystick = Pad()
            assert await until(
                lambda: (
                    near(obs.of("sim/state")[-1][1].alpha_cmd_deg, a1 + 1.0)
                    and near(obs.of("sim/state")[-1][1].bank_cmd_deg, -b1)
                )
            )

            status = obs.of("sim/status")[-1][1]
            assert status.controls_rejected == 0, status.rejected_by_reason
            # the sim goes away: the console says so
            obs.put("sim/command", M.make(M.SimCommand, action="stop", pilot_id="operator"))
            assert await until(lambda: "SIM GONE" in text_of(app, "warnings"))
            await pilot.press("q")
        assert app.return_code in (0, None)

    _run(scenario, sim, obs, link)


def test_authority_rules(procs, session_net):
    """pilot-1 (the console under test) holds control; console-b attaches and only
    watches; an intruder's control is rejected and counted; `a` hands control to
    the standby autopilot and back, bumplessly; `h` hands it to console-b; when
    console-b leaves, control returns to the autopilot."""
    session, ep = session_net
    obs = Observer(session, ep)
    sim = _sim(
        procs,
        session,
        ep,
        "--autopilot-id",
        "autopilot",
        "--on-pilot-lost",
        "autopilot",
        "--wait-for",
        "observer,pilot/pilot-1,pilot/autopilot",
    )
    procs(
        "pilot_node.node",
        "--pilot",
        "autopilot",
        "--standby",
        "--pilot-id",
        "autopilot",
        "--session",
        session,
        "--connect",
        ep,
    )
    link = ConsoleLink(session, "pilot-1", connect=[ep], guidance_expected=False)
    second = ConsoleLink(session, "console-b", connect=[ep], guidance_expected=False)
    app = ConsoleApp(link)

    def authority_events():
        return [m.detail for _, m in obs.of("sim/event") if m.event == "authority"]

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            assert await until(lambda: link.holds and controls(obs, "pilot-1"))
            # the second console: an observer that sends nothing
            assert await until(lambda: second.state is not None and second.holder == "pilot-1")
            second.control_changed()
            await asyncio.sleep(0.3)
            assert second.sent == 0 and not controls(obs, "console-b")
            assert not controls(obs, "autopilot")  # the standby stays silent
            # it may not grab control from a live holder: the sim refuses, and says so
            second.take_control()
            assert await until(lambda: second.note.startswith("sim refused"))
            assert link.holds and not second.holds
            # control from a pilot without authority: rejected, counted, an event
            obs.put(
                "pilot/control", M.make(M.PilotControl, pilot_id="console-b", seq=1, bank_deg=45.0)
            )
            assert await until(
                lambda: any(
                    s.rejected_by_reason.get("no_authority", 0) >= 1
                    for _, s in obs.of("sim/status")
                )
            )
            assert any(
                m.event == "control_rejected" and "console-b" in m.detail
                for _, m in obs.of("sim/event")
            )
            # the intruder's σ was not flown
            assert obs.of("sim/state")[-1][1].bank_cmd_deg != 45.0

            for _ in range(6):
                await pilot.press("up")  # pilot-1 flies α + 3°
            assert await until(
                lambda: near(obs.of("sim/state")[-1][1].alpha_cmd_deg, link.stick.command()[0])
            )
            a_flown = link.stick.command()[0]

            # a: autopilot on. Its first control continues from what the sim flies
            await pilot.press("a")
            assert await until(lambda: controls(obs, "autopilot"))
            assert "autopilot" in authority_events()
            first = controls(obs, "autopilot")[0]
            assert first.alpha_deg == pytest.approx(a_flown)  # bumpless
            assert await until(lambda: "AUTOPILOT" in text_of(app, "header"))
            n1 = len(controls(obs, "pilot-1"))
            await asyncio.sleep(0.3)
            assert len(controls(obs, "pilot-1")) == n1  # pilot-1 went quiet

            # a again: autopilot off, pilot-1 flies on from the current command
            await pilot.press("a")
            assert await until(lambda: len(controls(obs, "pilot-1")) > n1)
            assert controls(obs, "pilot-1")[n1].alpha_deg == pytest.approx(
                obs.of("sim/state")[-1][1].alpha_cmd_deg, abs=1e-9
            )
            assert authority_events()[-1] == "pilot-1"
            n_ap = len(controls(obs, "autopilot"))
            await asyncio.sleep(0.3)
            assert len(controls(obs, "autopilot")) == n_ap  # standby again

            # h: hand over to console-b, which now flies (and pilot-1 only watches)
            assert await until(lambda: "console-b" in (obs.of("sim/status")[-1][1].pilots))
            await pilot.press("h")
            assert await until(lambda: second.holds and controls(obs, "console-b"))
            assert await until(lambda: "OBSERVER" in text_of(app, "header"))
            await pilot.press("up")  # refused locally
            assert "do not hold" in text_of(
                app, "warnings"
            ) or "control is with console-b" in text_of(app, "warnings")
            # the count from a status published after the hand-over: pilot-1's control
            # for a step that was in flight as authority moved is refused, and counted,
            # and the status is only ~1 Hz (a run once read one from before that refusal)
            n_status = len(obs.of("sim/status"))
            assert await until(lambda: len(obs.of("sim/status")) > n_status + 1)
            rejected_before = obs.of("sim/status")[-1][1].rejected_by_reason.get("no_authority", 0)

            # console-b leaves: control goes to the autopilot
            second.close()
            assert await until(lambda: authority_events()[-1] == "autopilot")
            n_ap = len(controls(obs, "autopilot"))
            assert await until(lambda: len(controls(obs, "autopilot")) > n_ap + 5)
            assert any(m.event == "control_returned" for _, m in obs.of("sim/event"))
            status = obs.of("sim/status")[-1][1]
            # nobody sent control without authority after the intruder
            assert status.rejected_by_reason.get("no_authority", 0) == rejected_before
            await pilot.press("q")

    _run(scenario, sim, obs, link, second)
