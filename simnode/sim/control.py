"""Which control the sim accepts: decoding, authority, ordering, ranges.

Pure logic (no bus): the node hands every pilot/control payload to
`ControlGate.submit` and applies `latest`. Garbage, wrong types, NaN, wrong
schema versions and control from a pilot without authority are rejected and
counted by reason; out-of-range α and σ are clamped to the vehicle's range and
counted; nothing raises.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

from contract import messages as M


@dataclass
class Decision:
    accepted: bool
    reason: str = ""  # rejection reason, "clamped", or "repeat" (not a rejection)
    detail: str = ""
    msg: M.PilotControl | None = None


class ControlGate:
    def __init__(
        self, alpha_range_deg: tuple[float, float], bank_max_deg: float, authority: str | None
    ):
        self.alpha_min, self.alpha_max = alpha_range_deg
        self.bank_max = bank_max_deg
        self.authority = authority
        self.accepted = 0
        self.clamped = 0
        self.rejected_by_reason: collections.Counter = collections.Counter()
        self.latest: M.PilotControl | None = None
        self._last_seq: dict[str, int] = {}
        self._last_payload: dict[str, bytes] = {}
        self.repeats = 0  # the last accepted control again, byte for byte: ignored

    @property
    def rejected(self) -> int:
        return sum(self.rejected_by_reason.values())

    def _reject(self, reason: str, detail: str = "") -> Decision:
        self.rejected_by_reason[reason] += 1
        return Decision(False, reason, detail)

    def submit(
        self, payload: bytes, current_step: int | None = None, late_ok: bool = False
    ) -> Decision:
        """Decide on one pilot/control. current_step: the sim's step; a control answering
        a later one is refused (`future_step`), and an earlier one too (`stale_step`)
        unless late_ok (real time: the sim ticks on while the answer travels)."""
        try:
            msg = M.decode("pilot/control", payload)
        except M.MessageError as e:
            return self._reject(e.reason, str(e))
        if self.authority is None or msg.pilot_id != self.authority:
            return self._reject(
                "no_authority",
                f"pilot {msg.pilot_id!r} does not hold control (held by {self.authority!r})",
            )
        last = self._last_seq.get(msg.pilot_id)
        if last is not None and msg.seq <= last:
            if msg.seq == last and payload == self._last_payload.get(msg.pilot_id):
                # a pilot answering a state the sim said again: nothing new, nothing wrong
                self.repeats += 1
                return Decision(False, "repeat", f"seq {msg.seq} again")
            return self._reject("stale_seq", f"seq {msg.seq} after {last}")
        if current_step is not None and not late_ok and 0 <= msg.step < current_step:
            return self._reject("stale_step", f"answers step {msg.step}, sim is at {current_step}")
        if current_step is not None and msg.step > current_step:
            # no honest pilot answers a state it has not been sent: in lockstep taking it
            # would let the sim run ahead of its pilot; after a reset it answers the old path
            return self._reject("future_step", f"answers step {msg.step}, sim is at {current_step}")
        self._last_seq[msg.pilot_id] = msg.seq
        self._last_payload[msg.pilot_id] = bytes(payload)
        msg, notes = self.clamp(msg)
        if notes:
            self.clamped += 1
        self.accepted += 1
        self.latest = msg
        return Decision(True, "clamped" if notes else "", notes, msg)

    def clamp(self, msg: M.PilotControl) -> tuple[M.PilotControl, str]:
        """The control with α and σ inside the vehicle's range, and what was changed
        ("" if nothing). Also what `reentry resim` applies of a recorded control."""
        notes = []
        a, b = msg.alpha_deg, msg.bank_deg
        if a is not None and not self.alpha_min <= a <= self.alpha_max:
            notes.append(f"alpha_deg {a:g} → {min(max(a, self.alpha_min), self.alpha_max):g}")
            a = min(max(a, self.alpha_min), self.alpha_max)
        if b is not None and abs(b) > self.bank_max:
            notes.append(f"bank_deg {b:g} → {min(max(b, -self.bank_max), self.bank_max):g}")
            b = min(max(b, -self.bank_max), self.bank_max)
        if notes:
            msg = M.PilotControl(
                schema_version=msg.schema_version,
                pilot_id=msg.pilot_id,
                seq=msg.seq,
                step=msg.step,
                alpha_deg=a,
                bank_deg=b,
                jettison=msg.jettison,
                source=msg.source,
            )
        return msg, "; ".join(notes)

    def handover(self, pilot_id: str | None) -> None:
        self.authority = pilot_id


class Authority:
    """Who flies, and who may command the sim (pure rules, no bus).

    `holder` flies: the gate accepts control only from it. Commands (pause,
    handover, ...) come from the holder, from "operator", or from the pilot
    that handed control to the standby autopilot (`delegator`: autopilot on/off
    is a hand-over both ways, so the pilot who switched it on can switch it off).
    Control is *unclaimed* when nobody holds it, when its holder's liveliness
    token is gone, or when the autopilot flies it for nobody (it took over from a
    pilot who left): then any live pilot may claim it by handing it to itself.
    When the holder leaves, control goes to the autopilot (`on_pilot_lost =
    "autopilot"`, with an `autopilot_id`) or the last command holds ("hold").
    """

    def __init__(
        self, holder: str | None, autopilot_id: str | None = None, on_pilot_lost: str = "hold"
    ):
        if on_pilot_lost not in ("hold", "autopilot"):
            raise ValueError(f"on_pilot_lost {on_pilot_lost!r}: expected hold or autopilot")
        if on_pilot_lost == "autopilot" and not autopilot_id:
            raise ValueError("on_pilot_lost autopilot needs an autopilot id")
        self.holder = holder
        self.autopilot_id = autopilot_id
        self.on_pilot_lost = on_pilot_lost
        self.delegator: str | None = None
        self.alive: set[str] = set()

    @property
    def unclaimed(self) -> bool:
        return (
            self.holder is None
            or self.holder not in self.alive
            or (self.holder == self.autopilot_id and self.delegator is None)
        )

    def may_command(self, pilot_id: str, action: str, target: str = "") -> bool:
        if pilot_id in ("operator", self.holder) or (
            pilot_id == self.delegator and self.delegator is not None
        ):
            return True
        return action == "handover" and target == pilot_id and self.unclaimed

    def handover(self, by: str, target: str | None) -> bool:
        """Give control to `target` (None: nobody); True if the holder changed."""
        target = target or None
        old = self.holder
        if target is not None and target == self.autopilot_id:
            # the pilot who switched the autopilot on may switch it off again
            human = by not in ("operator", self.autopilot_id)
            self.delegator = (
                by if human and by == old else self.delegator if by == self.delegator else None
            )
        else:
            self.delegator = None
        self.holder = target
        return target != old

    def joined(self, pilot_id: str) -> None:
        self.alive.add(pilot_id)

    def lost(self, pilot_id: str) -> bool:
        """A pilot's token went away; True if that changed who holds control."""
        self.alive.discard(pilot_id)
        if pilot_id == self.delegator:
            self.delegator = None
        if pilot_id != self.holder or self.on_pilot_lost == "hold":
            return False
        self.holder, self.delegator = self.autopilot_id, None
        return True
