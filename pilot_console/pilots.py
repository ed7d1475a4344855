"""Scripted pilots: pure functions of the state they see → the command they send.

- HoldPilot: keeps the scenario's trim (sends an empty command, which in
  lockstep still answers the step).
- ProfilePilot: plays a time-tagged command profile (simnode.profile),
  sampled at the state's time, exactly as `reentry trajectory --profile`
  samples it at the start of each tick.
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


def from_spec(spec: str):
    """'hold' | 'profile:FILE' → a pilot (ProfileError / ValueError with what is allowed)."""
    if spec == "hold":
        return HoldPilot()
    if spec.startswith("profile:"):
        return ProfilePilot(Profile.load(spec.split(":", 1)[1]))
    raise ValueError(f"pilot {spec!r}: expected hold or profile:FILE")
