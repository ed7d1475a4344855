"""Fixed-rate clocks for the sim loop: real time, scaled, lockstep.

Real time sleeps to absolute deadlines (t0 + k·period): no drift, and a late
tick is counted as an overrun, never silently absorbed (stack-notes: absolute
deadlines give p99 jitter 0.44-0.7 ms at 100 Hz; relative sleeps drift 2 %).
Scaled is real time with the period divided by the factor. Lockstep has no
deadline: the loop runs as fast as its replies come (the node waits for them).
"""

from __future__ import annotations

import time

import numpy as np


def parse_clock(text: str) -> tuple[str, float]:
    """'realtime' | 'scaled:N' | 'lockstep' → (mode, factor)."""
    if text in ("realtime", "lockstep"):
        return text, 1.0
    if text.startswith("scaled:"):
        try:
            f = float(text.split(":", 1)[1])
        except ValueError:
            f = float("nan")
        if not (f > 0 and f < 1e6):
            raise ValueError(f"clock {text!r}: the factor must be a number > 0, e.g. scaled:2")
        return "scaled", f
    raise ValueError(f"clock {text!r}: expected realtime, scaled:N or lockstep")


class TickClock:
    """Deadlines for ticks of period 1/(rate·factor) wall seconds; keeps jitter stats."""

    def __init__(self, rate_hz: float, factor: float = 1.0, lockstep: bool = False):
        self.period_s = 1.0 / (rate_hz * factor)
        self.lockstep = lockstep
        self.t0 = time.perf_counter()
        self.k = 0
        self.overruns = 0
        self._late: list[float] = []

    def restart(self) -> None:
        self.t0 = time.perf_counter()
        self.k = 0

    def wait(self) -> float:
        """Sleep until the next tick's deadline; returns how late the wake-up was (s)."""
        self.k += 1
        if self.lockstep:
            return 0.0
        deadline = self.t0 + self.k * self.period_s
        now = time.perf_counter()
        if deadline > now:
            time.sleep(deadline - now)
        late = time.perf_counter() - deadline
        if late > self.period_s:
            self.overruns += 1
        self._late.append(late)
        return late

    def jitter_ms(self) -> tuple[float, float, float]:
        """(p50, p99, max) of the wake-up lateness since the last call, ms."""
        if not self._late:
            return 0.0, 0.0, 0.0
        a = np.abs(np.array(self._late)) * 1e3
        self._late.clear()
        return float(np.percentile(a, 50)), float(np.percentile(a, 99)), float(a.max())

    def elapsed_s(self) -> float:
        return time.perf_counter() - self.t0
