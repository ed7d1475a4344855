"""A joystick or gamepad, when one is present (optional: `pip install evdev`).

The stick is a rate command, as a person flies it: deflection beyond a
deadband commands a rate of change of α (pitch axis, up = more α) and σ
(roll axis), with a cubic blend so small deflections give fine control;
full deflection is `ALPHA_RATE_DPS` / `BANK_RATE_DPS`, about what the
vehicle can follow (α 5°/s, σ 20°/s). Button south/A: bank reversal, button
east/B: jettison. evdev is imported only here and only when asked; without
it (or without a device) `open_joystick()` returns None and the keys alone fly.
"""

from __future__ import annotations

import threading

DEADBAND = 0.08
ALPHA_RATE_DPS = 5.0
BANK_RATE_DPS = 20.0
EXPO = 0.6  # 0: linear, 1: cubic


def shaped(value: float, deadband: float = DEADBAND, expo: float = EXPO) -> float:
    """Axis position in [-1, 1] → command in [-1, 1]: zero inside the deadband,
    continuous at its edge, a linear/cubic blend beyond."""
    v = max(-1.0, min(1.0, value))
    if abs(v) <= deadband:
        return 0.0
    x = (abs(v) - deadband) / (1.0 - deadband)
    y = (1.0 - expo) * x + expo * x**3
    return y if v > 0 else -y


def rates(pitch: float, roll: float) -> tuple[float, float]:
    """(α rate, σ rate) in deg/s for axis positions in [-1, 1] (pitch up = −1 on
    most sticks: pulling back raises α)."""
    return -shaped(pitch) * ALPHA_RATE_DPS, shaped(roll) * BANK_RATE_DPS


class Joystick:
    """Reads one evdev device on a thread; `poll(dt)` → (Δα, Δσ, buttons pressed)."""

    def __init__(self, device):
        from evdev import ecodes

        self.dev = device
        self.ec = ecodes
        caps = dict(device.capabilities(absinfo=True)).get(ecodes.EV_ABS, [])
        self.info = {code: info for code, info in caps}
        self.axes = {ecodes.ABS_X: 0.0, ecodes.ABS_Y: 0.0}
        self.pressed: list[str] = []
        self.lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _norm(self, code, value) -> float:
        i = self.info.get(code)
        if i is None or i.max == i.min:
            return 0.0
        return 2.0 * (value - i.min) / (i.max - i.min) - 1.0

    def _read(self):
        ec = self.ec
        buttons = {ec.BTN_SOUTH: "reverse", ec.BTN_EAST: "jettison"}
        try:
            for e in self.dev.read_loop():
                with self.lock:
                    if e.type == ec.EV_ABS and e.code in self.axes:
                        self.axes[e.code] = self._norm(e.code, e.value)
                    elif e.type == ec.EV_KEY and e.value == 1 and e.code in buttons:
                        self.pressed.append(buttons[e.code])
        except OSError:
            pass  # unplugged: the keys still fly

    def poll(self, dt_s: float):
        with self.lock:
            da, db = rates(self.axes[self.ec.ABS_Y], self.axes[self.ec.ABS_X])
            pressed, self.pressed = self.pressed, []
        return da * dt_s, db * dt_s, pressed


def open_joystick():
    """The first device with X/Y axes, or None (no evdev, no device, no permission)."""
    try:
        import evdev
    except ImportError:
        return None
    try:
        for path in evdev.list_devices():
            dev = evdev.InputDevice(path)
            abs_codes = [
                c for c, _ in dict(dev.capabilities(absinfo=True)).get(evdev.ecodes.EV_ABS, [])
            ]
            if evdev.ecodes.ABS_X in abs_codes and evdev.ecodes.ABS_Y in abs_codes:
                return Joystick(dev)
    except OSError:
        return None
    return None
