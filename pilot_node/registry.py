"""The pilots by name: what `--pilot SPEC` means, for the pilot node and the launchers.

A spec is `hold`, `profile:FILE`, `autopilot` or `human-model[:key=value,...]`.
"""

from __future__ import annotations

from pilot_node.humanpilot import HumanModelPilot
from pilot_node.pilots import AutopilotPilot, HoldPilot, ProfilePilot
from simnode.profile import Profile


def from_spec(spec: str, every_steps: int | None = None, log=None):
    """'hold' | 'profile:FILE' | 'autopilot' | 'human-model[:k=v,...]' → a pilot
    (ProfileError / ValueError)."""
    if spec == "hold":
        return HoldPilot()
    if spec.startswith("profile:"):
        return ProfilePilot(Profile.load(spec.split(":", 1)[1]))
    if spec == "autopilot":
        return AutopilotPilot(every_steps, log=log)
    if spec == "human-model" or spec.startswith("human-model:"):
        return HumanModelPilot.from_options(spec.partition(":")[2], every_steps, log=log)
    raise ValueError(
        f"pilot {spec!r}: expected hold, profile:FILE, autopilot or human-model[:key=value,...]"
    )


def needs_guidance(spec: str) -> bool:
    """Does this pilot fly guidance/command (so a launcher must start guidance)?"""
    return spec == "autopilot" or spec.split(":", 1)[0] == "human-model"
