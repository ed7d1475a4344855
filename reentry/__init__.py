"""The applications, the top layer: the `reentry` command line and what it runs.

- cli.py          the command table (a command's module loads when it runs)
- trajectory.py   `reentry trajectory`, `reentry scenarios`; summary.py prints a flight
- launch.py       `reentry run`: a session's nodes as processes; fly.py `reentry fly`
- closedloop.py   a lockstep session in one process, equal to the bus bit for bit
- montecarlo.py   `reentry montecarlo`: dispersed closed-loop campaigns
- scenariogen.py  seeded random valid scenarios, flown closed loop
- soak.py, fuzz.py, security.py, warm.py   long sessions, hostile input,
                  credentials, the kernels compiled once
"""

__version__ = "0.1.0"
