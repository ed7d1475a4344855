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

from reentry import messages as M


@dataclass
class Decision:
    accepted: bool
    reason: str = ""                   # rejection reason, or "clamped"
    detail: str = ""
    msg: M.PilotControl | None = None


class ControlGate:
    def __init__(self, alpha_range_deg: tuple[float, float], bank_max_deg: float,
                 authority: str | None):
        self.alpha_min, self.alpha_max = alpha_range_deg
        self.bank_max = bank_max_deg
        self.authority = authority
        self.accepted = 0
        self.clamped = 0
        self.rejected_by_reason: collections.Counter = collections.Counter()
        self.latest: M.PilotControl | None = None
        self._last_seq: dict[str, int] = {}

    @property
    def rejected(self) -> int:
        return sum(self.rejected_by_reason.values())

    def _reject(self, reason: str, detail: str = "") -> Decision:
        self.rejected_by_reason[reason] += 1
        return Decision(False, reason, detail)

    def submit(self, payload: bytes, current_step: int | None = None) -> Decision:
        try:
            msg = M.decode("pilot/control", payload)
        except M.MessageError as e:
            return self._reject(e.reason, str(e))
        if self.authority is None or msg.pilot_id != self.authority:
            return self._reject("no_authority", f"pilot {msg.pilot_id!r} does not hold control "
                                                f"(held by {self.authority!r})")
        last = self._last_seq.get(msg.pilot_id)
        if last is not None and msg.seq <= last:
            return self._reject("stale_seq", f"seq {msg.seq} after {last}")
        if current_step is not None and 0 <= msg.step < current_step:
            return self._reject("stale_step", f"answers step {msg.step}, sim is at {current_step}")
        if current_step is not None and msg.step > current_step:
            # lockstep: no honest pilot answers a state it has not been sent; taking it
            # would let the sim run ahead of its pilot
            return self._reject("future_step", f"answers step {msg.step}, sim is at {current_step}")
        self._last_seq[msg.pilot_id] = msg.seq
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
            msg = M.PilotControl(schema_version=msg.schema_version, pilot_id=msg.pilot_id,
                                 seq=msg.seq, step=msg.step, alpha_deg=a, bank_deg=b,
                                 jettison=msg.jettison, source=msg.source)
        return msg, "; ".join(notes)

    def handover(self, pilot_id: str | None) -> None:
        self.authority = pilot_id
