"""Pause, single step, resume and reset through the bus; control rules seen
from outside: intruders rejected and counted, out-of-range clamped, garbage
rejected; state still published while paused."""

import time

from contract import messages as M
from tests.system.conftest import Observer, until


def test_pause_step_resume_reset_and_control_rules(procs, session_net):
    session, ep = session_net
    obs = Observer(session, ep)
    command = obs.command

    def last_state():
        return obs.of("sim/state")[-1][1]

    try:
        sim = procs(
            "simnode.sim",
            "etkin-glider-earth",
            "--session",
            session,
            "--listen",
            ep,
            "--authority",
            "tester",
            "--wait-for",
            "observer",
            "--pilot-timeout-s",
            "30",
        )
        assert until(lambda: len(obs.of("sim/state")) > 25, 30)

        command("pause")
        assert until(lambda: last_state().paused)
        t_paused = last_state().t_ns
        n = len(obs.of("sim/state"))
        time.sleep(0.5)
        held = [m for _, m in obs.of("sim/state")[n:]]
        assert len(held) >= 20  # still published at 50 Hz
        assert {m.t_ns for m in held} == {t_paused}  # dt = 0

        command("step")
        assert until(lambda: last_state().t_ns == t_paused + 20_000_000)
        time.sleep(0.2)
        assert last_state().t_ns == t_paused + 20_000_000  # exactly one tick

        # control: from the authority, out of range → clamped; garbage, intruders → rejected
        obs.put("pilot/control", M.make(M.PilotControl, pilot_id="tester", seq=1, bank_deg=200.0))
        obs.put("pilot/control", M.make(M.PilotControl, pilot_id="intruder", seq=1, bank_deg=10.0))
        obs.z.put(M.TOPICS["pilot/control"].key(session), b'{"schema_version":1,"seq":"x"}')
        command("resume")
        assert until(lambda: not last_state().paused and last_state().t_ns > t_paused + 5e8)
        assert until(lambda: abs(last_state().bank_cmd_deg - 80.0) < 1e-9)  # clamped to 80

        command("reset")
        assert until(lambda: any(m.event == "reset" for _, m in obs.of("sim/event")))
        assert until(lambda: last_state().t_ns < 5e8)

        assert until(lambda: any(s.controls_rejected >= 2 for _, s in obs.of("sim/status")), 5)
        status = obs.of("sim/status")[-1][1]
        assert status.rejected_by_reason.get("no_authority") == 1
        assert status.rejected_by_reason.get("wrong_type") == 1
        assert status.controls_clamped == 1 and status.pilot_id == "tester"
        events = {m.event for _, m in obs.of("sim/event")}
        assert {"pause", "step", "resume", "reset", "control_rejected", "control_clamped"} <= events

        command("stop")
        assert sim.wait(20) == 0, sim.err
    finally:
        obs.close()
