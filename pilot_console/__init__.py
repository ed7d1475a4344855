"""The pilot's consoles: a person flies from one, or watches, in a terminal or a browser.

- link.py      the console's bus side (one node: state in, pilot/control out),
               independent of the screen
- display.py   the instruments, the warnings and the footprint map, drawn as text
- actions.py   what the keys do to a link (the terminal and the browser alike)
- app.py       the textual application: keys, screen, redraws
- controls.py  the stick: keys and joystick to α and σ commands
- joystick.py  an evdev joystick or gamepad (optional)
- cli.py       `reentry console`: attach to a running session
- station.py   the pilot station in a browser: the server, each tab its own link
- webview.py   the station's frames: the instruments and the footprint as JSON
- static/      the station's page (HTML, JS, CSS; no build step)
"""
