"""Old flight logs stay readable: the upgrade table of message schema versions.

Every message carries `schema_version`; `contract.messages.decode` accepts only the
current one. A log written by an older reentry holds older versions: `decode`
here upgrades them step by step (v1 → v2 → ... → current) with the functions of
`UPGRADES`, one per (topic, from_version), each taking and returning the JSON
object, and then decodes the result as a current message (so an upgrade that
produces a wrong message is refused like any bad payload). A version newer than
this reentry reads, or an old one without an upgrade, is refused with a
MessageError (reason "schema_version") that says which and what to do.

This is the one place to add an upgrade when a topic's version is bumped in
contract/messages.py.
"""

from __future__ import annotations

from typing import Callable

import msgspec

from contract import messages as m

Upgrade = Callable[[dict], dict]


def _state_v1_to_v2(d: dict) -> dict:
    """sim/state v2 names the control in effect; a v1 log does not know it."""
    d.setdefault("control_seq", -1)
    d.setdefault("control_pilot_id", "")
    return d


def _scenario_v1_to_v2(d: dict) -> dict:
    """sim/scenario v2 says the sim's lockstep timeout; a v1 log does not know it."""
    d.setdefault("lockstep_timeout_s", None)
    return d


def _command_v1_to_v2(d: dict) -> dict:
    """guidance/command v1 said the same: its reasons and modes are a subset of v2's."""
    return d


def _command_v2_to_v3(d: dict) -> dict:
    """guidance/command v3 splits the miss along and across the track and adds the trim
    flown's: a v2 log has neither."""
    for k in (
        "miss_along_m",
        "miss_cross_m",
        "current_lat_deg",
        "current_lon_deg",
        "current_miss_m",
        "current_miss_along_m",
        "current_miss_cross_m",
    ):
        d.setdefault(k, None)
    return d


# (topic, from_version) → the function that makes it from_version + 1
def _status_v1_to_v2(d: dict) -> dict:
    """sim/status v2 counts late controls and the round trip; a v1 log has neither."""
    d.setdefault("controls_late", 0)
    return d


UPGRADES: dict[tuple[str, int], Upgrade] = {
    ("sim/status", 1): _status_v1_to_v2,
    ("sim/state", 1): _state_v1_to_v2,
    ("sim/scenario", 1): _scenario_v1_to_v2,
    ("guidance/command", 1): _command_v1_to_v2,
    ("guidance/command", 2): _command_v2_to_v3,
}

_probe = msgspec.json.Decoder(dict)


def version_of(data: bytes) -> int | None:
    """The schema_version of a payload, None if it has none (or is not a JSON object)."""
    try:
        v = _probe.decode(data).get("schema_version")
    except (msgspec.DecodeError, msgspec.ValidationError):
        return None
    return v if isinstance(v, int) and not isinstance(v, bool) else None


def decode(topic: str, data: bytes, table: dict[tuple[str, int], Upgrade] | None = None):
    """A current message of `topic` from a payload of any version this reentry knows;
    MessageError otherwise. Returns (message, from_version) — from_version is the
    payload's version when it was upgraded, None when it was current."""
    table = UPGRADES if table is None else table
    try:
        return m.decode(topic, data), None
    except m.MessageError as e:
        if e.reason != "schema_version":
            raise
    current = m.TOPICS[topic].version
    ver = version_of(data)
    if ver is None:  # pragma: no cover - decode said so
        raise m.MessageError("schema_version", f"{topic}: no schema_version")
    if ver > current:
        raise m.MessageError(
            "schema_version",
            f"{topic} v{ver} is newer than this reentry reads (v{current}): "
            "read the log with the reentry that wrote it, or a newer one",
        )
    d = _probe.decode(data)
    v = ver
    while v < current:
        fn = table.get((topic, v))
        if fn is None:
            raise m.MessageError(
                "schema_version",
                f"{topic} v{ver}: no upgrade from v{v} to v{v + 1} "
                f"(this reentry reads v{current}; see "
                "flightlog/upgrade.py)",
            )
        d = fn(dict(d))
        v += 1
        d["schema_version"] = v
    try:
        return m.decode(topic, msgspec.json.encode(d)), ver
    except m.MessageError as e:
        raise m.MessageError(e.reason, f"{topic} v{ver} upgraded to v{current}: {e}") from None
