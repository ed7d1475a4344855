"""Session files: how `reentry console --session ID` finds a running session.

A launcher (`reentry fly`, `reentry run`) writes one small JSON file per
session while it runs: the zenoh endpoints each node listens on, the
launcher's pid, the scenario, the pilot ids of the session. A console reads
it and connects to every node (zenoh peers do not forward for each other, so
a console linked to the sim alone would not hear guidance). The file lives in
`$REENTRY_RUNTIME_DIR`, else `$XDG_RUNTIME_DIR/reentry`, else
/tmp/reentry-sessions, and is removed when the launcher ends.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

_ID = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


class SessionError(ValueError):
    pass


def runtime_dir() -> Path:
    if os.environ.get("REENTRY_RUNTIME_DIR"):
        return Path(os.environ["REENTRY_RUNTIME_DIR"])
    if os.environ.get("XDG_RUNTIME_DIR"):
        return Path(os.environ["XDG_RUNTIME_DIR"]) / "reentry"
    return Path("/tmp/reentry-sessions")


def path_of(session: str) -> Path:
    if not _ID.match(session):
        raise SessionError(f"session id {session!r}: letters, digits, '.', '_' and '-' only")
    return runtime_dir() / f"{session}.json"


def write(session: str, endpoints: dict[str, list[str]], **info) -> Path:
    """Write the session's file (atomically: a reader never sees half of it)."""
    p = path_of(session)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(
        json.dumps(
            {"session": session, "pid": os.getpid(), "endpoints": endpoints, **info}, indent=1
        )
    )
    tmp.replace(p)
    return p


def read(session: str) -> dict:
    """The session's file, or SessionError saying why not (none, stale, broken)."""
    p = path_of(session)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        known = (
            sorted(q.stem for q in runtime_dir().glob("*.json")) if runtime_dir().is_dir() else []
        )
        raise SessionError(
            f"no running session {session!r} (no {p}); running: {', '.join(known) or 'none'}"
        ) from None
    except (OSError, ValueError) as e:
        raise SessionError(f"{p}: unreadable session file: {e}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("endpoints"), dict):
        raise SessionError(f"{p}: not a session file (no endpoints)")
    pid = doc.get("pid")
    if isinstance(pid, int) and not _alive(pid):
        raise SessionError(
            f"session {session!r} is not running any more (launcher pid {pid} gone; stale file {p})"
        )
    return doc


def connect_endpoints(doc: dict) -> list[str]:
    """Every node's endpoints, sim first, each once."""
    eps = doc["endpoints"]
    out: list[str] = []
    for role in sorted(eps, key=lambda r: r != "sim"):
        for ep in eps[role]:
            if ep not in out:
                out.append(ep)
    return out


def remove(session: str) -> None:
    try:
        path_of(session).unlink()
    except (FileNotFoundError, SessionError):
        pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
