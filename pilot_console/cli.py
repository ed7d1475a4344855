"""`reentry console --session ID`: attach a console to a running session.

The session is found through its session file (contract.sessions: the
endpoints of every node, written by `reentry fly` / `reentry run`), or
`--connect EP` (repeatable), or `--router EP` (a client of the session's router,
`reentry router`). The console joins as a pilot that does not hold
control (an observer until the holder hands over, `h` on its console, or
until control is free: `t` takes it), or `--observer` (never flies).
Quitting leaves the session running. textual is imported only when it runs.
"""

from __future__ import annotations

import signal
import sys

from contract import sessions
from pilot_console.app import ConsoleApp
from pilot_console.joystick import open_joystick
from pilot_console.link import ConsoleLink, add_attach_args, attach_endpoints


def attach(
    session: str,
    connect=(),
    pilot_id=None,
    observer=False,
    autopilot_id="autopilot",
    guidance_expected=True,
):
    """A link to a session: to `connect` if given, else to every endpoint of its
    session file (SessionError if there is none)."""
    eps = list(connect)
    if not eps:
        doc = sessions.read(session)
        eps = sessions.connect_endpoints(doc)
        # no guidance node in the session: its silence is no warning
        guidance_expected = guidance_expected and "guidance" in doc["endpoints"]
        autopilot_id = doc.get("autopilot_id") or autopilot_id
    return ConsoleLink(
        session,
        pilot_id,
        connect=eps,
        observer=observer,
        autopilot_id=autopilot_id,
        guidance_expected=guidance_expected,
    )


def main(args) -> int:
    try:
        connect = attach_endpoints(args)
        if not connect:
            sessions.read(args.session)
        if not sys.stdout.isatty():
            raise sessions.SessionError("needs a terminal (stdout is not a tty)")
        link = attach(args.session, connect, args.pilot_id, args.observer, args.autopilot_id)
    except sessions.SessionError as e:
        print(f"reentry console: {e}", file=sys.stderr)
        return 2
    try:
        ConsoleApp(
            link,
            joystick=None if args.no_joystick else open_joystick(),
            exit_signals=(signal.SIGHUP, signal.SIGTERM),
        ).run_until_signalled()
    finally:
        link.close()
    return 0


def add_args(ap) -> None:
    add_attach_args(ap)
    ap.add_argument("--pilot-id", help="this console's pilot id (default console-<random>)")
    ap.add_argument(
        "--observer",
        action="store_true",
        help="watch only: never takes control (token role observer)",
    )
    ap.add_argument("--autopilot-id", default="autopilot", help="the session's standby autopilot")
    ap.add_argument("--no-joystick", action="store_true", help="ignore a joystick or gamepad")
