"""The console's command and what the keys (and a joystick) do to it. Pure.

The command is unset until `engage(state)`: taking control starts from the
α and σ the sim is commanding at that moment (bumpless: nothing jumps when
control comes back from the autopilot or another console). Steps are
clamped to the vehicle's range, so the command shown is the command flown.
A held key steps repeatedly at the terminal's key-repeat rate.
"""

from __future__ import annotations

import threading


class Stick:
    def __init__(
        self,
        alpha_range_deg=(0.0, 90.0),
        bank_max_deg: float = 180.0,
        alpha_step_deg: float = 0.5,
        bank_step_deg: float = 2.0,
    ):
        self.alpha_min, self.alpha_max = alpha_range_deg
        self.bank_max = bank_max_deg
        self.alpha_step, self.bank_step = alpha_step_deg, bank_step_deg
        self.alpha_deg: float | None = None
        self.bank_deg: float | None = None
        self.jettison = False
        self.lock = threading.Lock()

    def set_limits(self, alpha_range_deg, bank_max_deg) -> None:
        with self.lock:
            self.alpha_min, self.alpha_max = alpha_range_deg
            self.bank_max = bank_max_deg

    @property
    def engaged(self) -> bool:
        return self.alpha_deg is not None

    def engage(self, state) -> None:
        with self.lock:
            self.alpha_deg, self.bank_deg = state.alpha_cmd_deg, state.bank_cmd_deg
            self.jettison = not state.drag_body_attached and self.jettison

    def release(self) -> None:
        with self.lock:
            self.alpha_deg = self.bank_deg = None

    def _clamp(self):
        self.alpha_deg = min(max(self.alpha_deg, self.alpha_min), self.alpha_max)
        self.bank_deg = min(max(self.bank_deg, -self.bank_max), self.bank_max)

    def nudge(self, alpha_steps: float = 0.0, bank_steps: float = 0.0) -> bool:
        """Step α and σ by whole (or fractional: a joystick) steps; False if not engaged."""
        with self.lock:
            if self.alpha_deg is None:
                return False
            self.alpha_deg += alpha_steps * self.alpha_step
            self.bank_deg += bank_steps * self.bank_step
            self._clamp()
            return True

    def move(self, dalpha_deg: float, dbank_deg: float) -> bool:
        with self.lock:
            if self.alpha_deg is None:
                return False
            self.alpha_deg += dalpha_deg
            self.bank_deg += dbank_deg
            self._clamp()
            return True

    def reverse(self) -> bool:
        """Bank reversal: σ → −σ (the sim flies it through zero at its bank rate)."""
        with self.lock:
            if self.bank_deg is None:
                return False
            self.bank_deg = -self.bank_deg
            return True

    def jettison_now(self) -> bool:
        with self.lock:
            if self.alpha_deg is None:
                return False
            self.jettison = True
            return True

    def command(self) -> tuple[float | None, float | None, bool]:
        with self.lock:
            return self.alpha_deg, self.bank_deg, self.jettison
