"""A model of a person flying the console, for tests of the human loop.

It reads the recommended trim off the guidance display and moves the
controls toward it as a person would:

- reaction delay: it acts on what the display showed `reaction_s` ago;
- discrete corrections: it picks a new aim every `correction_s`, not
  continuously;
- noise: each aim is off by a Gaussian error (`noise_alpha_deg`,
  `noise_bank_deg`: reading a display and setting a key are not exact). The
  error is on the size of σ, never its sign: a person who reads "bank left"
  does not bank right;
- finite rate: the command moves toward the aim at `alpha_rate_dps` and
  `bank_rate_dps` (a held key repeats at a finite rate);
- bank reversals: when the display's σ has the other sign from the one
  commanded, the person presses the reversal key (σ → −σ at once, as the
  console's `r`), so the vehicle rolls through at its own bank rate, and then
  aims at the new σ as usual. Stepped through with the σ keys at
  `bank_rate_dps` instead, the capsule's reversal near the peak load (+77° to
  −84°) takes 21 s instead of the vehicle's 8 s, most of it near lift-up: the
  predicted landing goes from 13 to 62 km across the track from the
  destination, beyond what the constant bank left can take out (a 54 km
  miss), or the capsule lofts (6 of 20 seeds: 250-1,360 km long, at 10 g);
- a control whose recommendation is the command itself is left alone: the
  display shows the same number twice and asks nothing. The capsule's
  guidance hands back the α it is commanded (it flies at trim and steers in
  bank); a noisy aim at that echo is a random walk, which took α from 20° to
  9-31° in a flight (the vehicle's range ends at 30°).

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

from pilot_node.pilots import AutopilotPilot, RateLimiter

SAME_DEG = 1e-6  # the same number, through the wire's float round trips

DEFAULTS = {
    "reaction_s": 0.4,
    "correction_s": 1.0,
    "noise_alpha_deg": 0.5,
    "noise_bank_deg": 2.0,
    "alpha_rate_dps": 3.0,
    "bank_rate_dps": 8.0,
    "seed": 0.0,
}


class HumanModelPilot:
    name = "human-model"
    subscriptions = AutopilotPilot.subscriptions
    threaded = True

    def __init__(
        self,
        every_steps: int | None = None,
        reaction_s: float = 0.4,
        correction_s: float = 1.0,
        noise_alpha_deg: float = 0.5,
        noise_bank_deg: float = 2.0,
        alpha_rate_dps: float = 3.0,
        bank_rate_dps: float = 8.0,
        seed: int = 0,
        log=None,
    ):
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
        # (t_s, recommended α, σ, commanded α, σ) shown
        self._seen: collections.deque = collections.deque()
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
                raise ValueError(
                    f"human-model option {item!r}: expected key=value with key "
                    f"one of {', '.join(DEFAULTS)}"
                )
            try:
                v = float(val)
            except ValueError:
                raise ValueError(f"human-model option {key} = {val!r} is not a number") from None
            if not math.isfinite(v) or (v < 0 and key != "seed"):
                raise ValueError(
                    f"human-model option {key} = {val!r}: expected a finite number >= 0"
                )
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
            self._reset()  # the sim was reset
        self._last_t = t
        a_rec, b_rec, _ = self.guide.command(state)
        self._seen.append((t, a_rec, b_rec, state.alpha_cmd_deg, state.bank_cmd_deg))
        # what the display showed reaction_s ago (the newest sample at least that old)
        while len(self._seen) > 1 and self._seen[1][0] <= t - self.reaction_s:
            self._seen.popleft()
        t_shown, a_seen, b_seen, a_cmd, b_cmd = self._seen[0]
        if self._alpha.value is None:
            # the hands start where the controls are: no jump at take-over
            self._alpha.seed(state.alpha_cmd_deg, t)
            self._bank.seed(state.bank_cmd_deg, t)
        shown = t_shown <= t - self.reaction_s
        hand = self._bank.value
        if shown and b_seen is not None and hand is not None and b_seen * hand < 0.0:
            self._bank.seed(-hand, t)  # the reversal key, then a fresh aim
            self._next_correction_s = -math.inf
        if shown and t >= self._next_correction_s:
            na, nb = self.noise
            ea, eb = self.rng.gauss(0.0, na), self.rng.gauss(0.0, nb)
            self._aim = (
                self._aim_at(a_seen, a_cmd, ea, self._alpha, False),
                self._aim_at(b_seen, b_cmd, eb, self._bank, True),
            )
            self._next_correction_s = t + self.correction_s
        return self._alpha.step(self._aim[0], t), self._bank.step(self._aim[1], t), False

    @staticmethod
    def _aim_at(rec, cmd, error, hand, signed):
        """The aim for one control: the recommendation `rec` off by `error` (on its
        size, if `signed`), or where the hand is when `rec` is the command `cmd`
        that was shown with it."""
        if rec is None:
            return None
        if cmd is not None and abs(rec - cmd) < SAME_DEG:
            return hand.value
        aim = rec + error
        if signed and aim * rec < 0.0:
            return 0.0  # an error past zero: wings level, not the other way
        return aim
