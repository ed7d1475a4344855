"""Scripted pilots: pure functions of the state they see → the command they send.

- HoldPilot: keeps the scenario's trim (sends an empty command, which in
  lockstep still answers the step).
- ProfilePilot: plays a time-tagged command profile (simnode.profile),
  sampled at the state's time, exactly as `reentry trajectory --profile`
  samples it at the start of each tick.
- AutopilotPilot: flies guidance/command (the sim's rate limits do the rest).
- HumanModelPilot (humanpilot.py): follows guidance/command like a person
  at the console: reaction delay, noise, finite rate.
- Bumpless: wraps a pilot that takes control mid-flight (the standby
  autopilot) so its command starts at what the sim was commanding.
"""

from __future__ import annotations

import threading
import time

from contract.messages import guidance_wait_s
from simnode.profile import Profile


class HoldPilot:
    name = "hold"

    def command(self, state) -> tuple[float | None, float | None, bool]:
        return None, None, False


class ProfilePilot:
    name = "profile"

    def __init__(self, profile: Profile):
        self.profile = profile

    def command(self, state):
        c = self.profile.at(state.t_ns * 1e-9)
        if c is None:
            return None, None, False
        return c.alpha_deg, c.bank_deg, c.jettison


class RateLimiter:
    """A value that moves toward its target at most `rate_per_s` per second of
    sim time (a person's hand, a bumpless ramp). Unseeded until the first value."""

    def __init__(self, rate_per_s: float):
        self.rate = rate_per_s
        self.value: float | None = None
        self.t_s: float | None = None

    def seed(self, value: float | None, t_s: float) -> None:
        self.value, self.t_s = value, t_s

    def step(self, target: float | None, t_s: float) -> float | None:
        if target is None:
            self.t_s = t_s
            return self.value
        if self.value is None or self.t_s is None or t_s < self.t_s:
            self.seed(target, t_s)  # first value, or the sim was reset
            return target
        room = self.rate * (t_s - self.t_s)
        self.value = self.value + max(-room, min(room, target - self.value))
        self.t_s = t_s
        return self.value


class Bumpless:
    """A pilot taking control mid-flight without a jump: from `engage()` on, its
    command starts at the one the sim is applying (the state's α and σ
    commands) and ramps to the wrapped pilot's at finite rates; once there it
    passes the wrapped pilot's commands through unchanged."""

    def __init__(self, pilot, alpha_rate_dps: float = 5.0, bank_rate_dps: float = 10.0):
        self.pilot = pilot
        self.name = pilot.name
        self.subscriptions = getattr(pilot, "subscriptions", ())
        self.threaded = getattr(pilot, "threaded", False)
        self._a, self._b = RateLimiter(alpha_rate_dps), RateLimiter(bank_rate_dps)
        self.ramping = False

    def on_message(self, topic, msg):
        self.pilot.on_message(topic, msg)

    @property
    def source(self) -> str:
        return getattr(self.pilot, "source", self.pilot.name)

    def engage(self) -> None:
        self.ramping = True
        self._a.seed(None, 0.0)
        self._b.seed(None, 0.0)

    def command(self, state):
        a, b, j = self.pilot.command(state)
        if not self.ramping:
            return a, b, j
        t = state.t_ns * 1e-9
        if self._a.value is None:
            self._a.seed(state.alpha_cmd_deg, t)
            self._b.seed(state.bank_cmd_deg, t)
        a_out, b_out = self._a.step(a, t), self._b.step(b, t)
        if (a is None or a_out == a) and (b is None or b_out == b):
            self.ramping = False
        return a_out, b_out, j


class AutopilotPilot:
    """Flies guidance/command.

    Lockstep (`every_steps` set): it answers state k with the command guidance computed
    for the last multiple of every_steps at or before k, waiting for it (in every phase
    but the end: guidance answers the coast, a paused state, a scenario without a
    destination): deterministic. In real time it flies the latest command.

    Guidance silent (real time: for `stale_s`; lockstep: `wait_s`, derived from the
    sim's lockstep timeout so that the sim never gives up on the pilot first) → it holds
    its last command and says so in the control's `source`; until guidance speaks
    again it waits only `wait_s * RECOVER_FRACTION` a step, so that a session whose
    guidance is gone flies on at once instead of `wait_s` a step.

    Timelines: a sim reset sends the states back to step 0. The states and guidance's
    commands each arrive in their publisher's order, so a step that goes back in
    either stream starts a new timeline of that stream; commands are kept by (timeline,
    step) and looked up in the state's timeline: a command guidance computed before
    the reset is never flown after it."""

    name = "autopilot"
    subscriptions = ("guidance/command",)
    threaded = True  # it may wait for guidance: not on zenoh's thread
    RECOVER_FRACTION = 0.05

    def __init__(
        self,
        every_steps: int | None = None,
        wait_s: float | None = None,
        stale_s: float = 3.0,
        log=None,
    ):

        self.every = every_steps
        self.wait_s = guidance_wait_s() if wait_s is None else wait_s
        self.stale_s = stale_s
        self.log = log or (lambda msg: None)
        self._cv = threading.Condition()
        self._cmds: dict[tuple[int, int], object] = {}
        self._cmd_line = 0  # commands' timeline, and the last command's step
        self._cmd_step: int | None = None
        self._state_line = 0  # states' timeline, and the last state's step
        self._state_step: int | None = None
        self._latest = None
        self._latest_wall = None
        self._missed = False
        self.holding = False

    def on_message(self, topic, msg):
        with self._cv:
            if self.every:  # lockstep looks commands up by step; real time
                if self._cmd_step is not None and msg.step <= self._cmd_step:
                    self._cmd_line += 1  # guidance answers a step once: a reset
                self._cmd_step = msg.step
                self._cmds[(self._cmd_line, msg.step)] = msg  # needs only the latest
            self._latest = msg
            self._latest_wall = time.monotonic()
            self._missed = False
            self._cv.notify_all()

    def _hold(self, why: str):
        if not self.holding:
            self.log(f"autopilot: {why}; holding the last command")
        self.holding = True

    def _new_state(self, state) -> None:
        """Follow the states' timeline; a reset forgets what the old one knew."""
        if self._state_step is not None and state.step < self._state_step:
            self._state_line += 1
            self._latest = None
            self.holding = self._missed = False
        self._state_step = state.step

    def command(self, state):
        with self._cv:
            self._new_state(state)
            if self.every:
                want = (self._state_line, state.step - state.step % self.every)
                if state.phase != "ended":
                    wait = self.wait_s * (self.RECOVER_FRACTION if self._missed else 1.0)
                    got = self._cv.wait_for(lambda: want in self._cmds, timeout=wait)
                    if not got:
                        self._missed = True
                cmd = self._cmds.get(want)
                for k in [k for k in self._cmds if k < want]:
                    del self._cmds[k]
                if cmd is None and state.phase != "ended":
                    self._hold(f"no guidance for step {want[1]} within {self.wait_s:g} s")
                    cmd = (
                        self._latest
                        if self._latest is not None and (self._latest.step <= state.step)
                        else None
                    )
                elif cmd is not None:
                    self.holding = False
            else:
                cmd = self._latest
                if cmd is not None and time.monotonic() - self._latest_wall > self.stale_s:
                    self._hold(f"guidance silent for {self.stale_s:g} s")
                elif cmd is not None:
                    self.holding = False
        if cmd is None:
            return None, None, False
        return cmd.alpha_deg, cmd.bank_deg, False

    @property
    def source(self) -> str:
        return "autopilot:holding" if self.holding else "autopilot"
