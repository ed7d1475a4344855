"""Scripted pilots: pure functions of the state they see → the command they send.

- HoldPilot: keeps the scenario's trim (sends an empty command, which in
  lockstep still answers the step).
- ProfilePilot: plays a time-tagged command profile (simnode.profile),
  sampled at the state's time, exactly as `reentry trajectory --profile`
  samples it at the start of each tick.
- AutopilotPilot: flies guidance/command (the sim's rate limits do the rest).
"""
from __future__ import annotations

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


def from_spec(spec: str, every_steps: int | None = None, log=None):
    """'hold' | 'profile:FILE' | 'autopilot' → a pilot (ProfileError / ValueError)."""
    if spec == "hold":
        return HoldPilot()
    if spec.startswith("profile:"):
        return ProfilePilot(Profile.load(spec.split(":", 1)[1]))
    if spec == "autopilot":
        return AutopilotPilot(every_steps, log=log)
    raise ValueError(f"pilot {spec!r}: expected hold, profile:FILE or autopilot")


class AutopilotPilot:
    """Flies guidance/command. In lockstep (`every_steps` set) it answers state k
    with the command computed for the last multiple of every_steps at or before
    k, waiting for it: deterministic. In real time it flies the latest command.
    Guidance silent (real time: for `stale_s`; lockstep: `wait_s`) → it holds
    its last command and says so in the control's `source`."""
    name = "autopilot"
    subscriptions = ("guidance/command",)
    threaded = True         # it may wait for guidance: not on zenoh's thread

    def __init__(self, every_steps: int | None = None, wait_s: float = 10.0,
                 stale_s: float = 3.0, log=None):
        import threading
        self.every = every_steps
        self.wait_s = wait_s
        self.stale_s = stale_s
        self.log = log or (lambda msg: None)
        self._cv = threading.Condition()
        self._cmds: dict[int, object] = {}
        self._latest = None
        self._latest_wall = None
        self.holding = False

    def on_message(self, topic, msg):
        import time
        with self._cv:
            if self.every:              # lockstep looks commands up by step; real time
                self._cmds[msg.step] = msg      # needs only the latest (no growth in a soak)
            if self._latest is None or msg.step >= self._latest.step:
                self._latest = msg
                self._latest_wall = time.monotonic()
            self._cv.notify_all()

    def _hold(self, why: str):
        if not self.holding:
            self.log(f"autopilot: {why}; holding the last command")
        self.holding = True

    def command(self, state):
        import time
        with self._cv:
            if self.every:
                want = state.step - state.step % self.every
                if state.phase == "entry" and not state.paused:
                    self._cv.wait_for(lambda: want in self._cmds, timeout=self.wait_s)
                cmd = self._cmds.get(want)
                for k in [k for k in self._cmds if k < want]:
                    del self._cmds[k]
                if cmd is None and state.phase == "entry" and not state.paused:
                    self._hold(f"no guidance for step {want} within {self.wait_s:g} s")
                    cmd = self._latest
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
