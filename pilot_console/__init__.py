"""The terminal console: a person flies from it, or watches.

- link.py      the console's bus side (one node: state in, pilot/control out),
               independent of the screen
- display.py   the instruments and the footprint map, drawn as text
- app.py       the textual application: keys, screen, redraws
- controls.py  the stick: keys and joystick to α and σ commands
- joystick.py  an evdev joystick or gamepad (optional)
- cli.py       `reentry console`: attach to a running session
"""
