"""What the console's keys do to a link, whatever the screen: the terminal app and the
browser station call the same actions.

Each action returns the console's word to the pilot ("" when there is nothing to say):
a flying key refused says why (an observer, control held by someone else, no state
yet). The names are those of the keys' bindings: alpha(steps), bank(steps), reverse,
jettison, autopilot, take, hand_over, pause, reset; `move` takes a rate command in
degrees (a joystick, a gamepad).
"""

from __future__ import annotations


class Actions:
    def __init__(self, link):
        self.link = link

    def _fly(self, change) -> str:
        link = self.link
        if not link.holds:
            if link.observer:
                return "observer: you do not hold control"
            return f"control is with {link.holder or 'nobody'} (t: take it when free)"
        if not change():
            return "no state yet"
        link.control_changed()
        return ""

    def alpha(self, steps: float) -> str:
        return self._fly(lambda: self.link.stick.nudge(alpha_steps=steps))

    def bank(self, steps: float) -> str:
        return self._fly(lambda: self.link.stick.nudge(bank_steps=steps))

    def reverse(self) -> str:
        return self._fly(self.link.stick.reverse)

    def jettison(self) -> str:
        return self._fly(self.link.stick.jettison_now)

    def move(self, dalpha_deg: float, dbank_deg: float) -> str:
        """A rate command's step: α and σ moved by these degrees (a stick, not a key)."""
        return self._fly(lambda: self.link.stick.move(dalpha_deg, dbank_deg))

    # an observer sends no sim/command: it is told so, rather than "asked for control"
    OBSERVER_SENDS_NOTHING = "observer: sends nothing"

    def autopilot(self) -> str:
        if self.link.observer:
            return self.OBSERVER_SENDS_NOTHING
        return self.link.toggle_autopilot()

    def take(self) -> str:
        if self.link.observer:
            return self.OBSERVER_SENDS_NOTHING
        return self.link.take_control()

    def hand_over(self) -> str:
        if self.link.observer:
            return self.OBSERVER_SENDS_NOTHING
        return self.link.hand_over()

    def pause(self) -> str:
        if self.link.observer:
            return self.OBSERVER_SENDS_NOTHING
        st = self.link.state
        self.link.send_command("resume" if st is not None and st.paused else "pause")
        return ""

    def reset(self) -> str:
        if self.link.observer:
            return self.OBSERVER_SENDS_NOTHING
        self.link.send_command("reset")
        return "reset"

    def tell(self, note: str) -> None:
        """The console's last word to the pilot (a refusal from the sim replaces it)."""
        self.link.tell(note)
