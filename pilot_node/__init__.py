"""The scripted pilots and the pilot node.

- pilots.py      hold, a command profile, the autopilot (flies guidance/command),
                 the bumpless wrapper of a standby autopilot
- humanpilot.py  a model of a person flying guidance/command: delay, noise, rate
- registry.py    what `--pilot SPEC` means
- node.py        the pilot node: answers every sim/state with a pilot/control
"""
