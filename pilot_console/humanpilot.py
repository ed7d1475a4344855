"""A model of a person flying the console, for tests of the human loop.

It reads the recommended trim off the guidance display and moves the
controls toward it as a person would:

- reaction delay: it acts on what the display showed `reaction_s` ago;
- discrete corrections: it picks a new aim every `correction_s`, not
  continuously;
- noise: each aim is off by a Gaussian error (`noise_alpha_deg`,
  `noise_bank_deg`: reading a display and setting a key are not exact);
- finite rate: the command moves toward the aim at `alpha_rate_dps` and
  `bank_rate_dps` (a held key repeats at a finite rate).

Time is the sim's (the states' `t_ns`) and the noise comes from a seeded
generator, so in lockstep a run is repeatable. The recommended trim is the
AutopilotPilot's (the guidance/command in force at a state, with its
lockstep semantics), so the model sees exactly what the autopilot would fly.
Selected with `--pilot human-model` or `human-model:reaction_s=0.8,seed=3`.
"""
from __future__ import annotations

import collections
import math
import random

from .pilots import AutopilotPilot, RateLimiter

DEFAULTS = {"reaction_s": 0.4, "correction_s": 1.0, "noise_alpha_deg": 0.5,
            "noise_bank_deg": 2.0, "alpha_rate_dps": 3.0, "bank_rate_dps": 8.0, "seed": 0.0}


class HumanModelPilot:
    name = "human-model"
    subscriptions = AutopilotPilot.subscriptions
    threaded = True

    def __init__(self, every_steps: int | None = None, reaction_s: float = 0.4,
                 correction_s: float = 1.0, noise_alpha_deg: float = 0.5,
                 noise_bank_deg: float = 2.0, alpha_rate_dps: float = 3.0,
                 bank_rate_dps: float = 8.0, seed: int = 0, log=None):
        self.guide = AutopilotPilot(every_steps, log=log)
        self.reaction_s = reaction_s
        self.correction_s = correction_s
        self.noise = (noise_alpha_deg, noise_bank_deg)
        self.seed = int(seed)
        self._alpha = RateLimiter(alpha_rate_dps)
        self._bank = RateLimiter(bank_rate_dps)
        self._reset()

    def _reset(self):
        self.rng = random.Random(self.seed)
        self._seen: collections.deque = collections.deque()    # (t_s, alpha, bank) shown
        self._aim: tuple[float | None, float | None] = (None, None)
        self._next_correction_s = -math.inf
        self._last_t = -math.inf
        self._alpha.seed(None, 0.0)
        self._bank.seed(None, 0.0)

    @classmethod
    def from_options(cls, text: str, every_steps=None, log=None) -> "HumanModelPilot":
        """'reaction_s=0.8,seed=3' → a model (ValueError naming the bad option)."""
        opts = {}
        for item in filter(None, (p.strip() for p in text.split(","))):
            key, sep, val = item.partition("=")
            if not sep or key not in DEFAULTS:
                raise ValueError(f"human-model option {item!r}: expected key=value with key "
                                 f"one of {', '.join(DEFAULTS)}")
            try:
                v = float(val)
            except ValueError:
                raise ValueError(f"human-model option {key} = {val!r} is not a number") from None
            if not math.isfinite(v) or (v < 0 and key != "seed"):
                raise ValueError(f"human-model option {key} = {val!r}: expected a finite "
                                 f"number >= 0")
            opts[key] = v
        return cls(every_steps, log=log, **opts)

    def on_message(self, topic, msg):
        self.guide.on_message(topic, msg)

    @property
    def source(self) -> str:
        return "human-model:holding" if self.guide.holding else "human-model"

    def command(self, state):
        t = state.t_ns * 1e-9
        if t < self._last_t:
            self._reset()                      # the sim was reset
        self._last_t = t
        a_rec, b_rec, _ = self.guide.command(state)
        self._seen.append((t, a_rec, b_rec))
        # what the display showed reaction_s ago (the newest sample at least that old)
        while len(self._seen) > 1 and self._seen[1][0] <= t - self.reaction_s:
            self._seen.popleft()
        t_shown, a_seen, b_seen = self._seen[0]
        if self._alpha.value is None:
            # the hands start where the controls are: no jump at take-over
            self._alpha.seed(state.alpha_cmd_deg, t)
            self._bank.seed(state.bank_cmd_deg, t)
        if t_shown <= t - self.reaction_s and t >= self._next_correction_s:
            na, nb = self.noise
            self._aim = (None if a_seen is None else a_seen + self.rng.gauss(0.0, na),
                         None if b_seen is None else b_seen + self.rng.gauss(0.0, nb))
            self._next_correction_s = t + self.correction_s
        return self._alpha.step(self._aim[0], t), self._bank.step(self._aim[1], t), False
