"""Results locks of whole flights that say what changed.

A lock holds, for each topic of a flight, the count and hash of every message (the
exact claim), a short digest of each message (to find the first one that differs)
and the messages themselves: every one of the sparse topics, every tenth of the
dense ones and the last. A failure names the topic, the first message that
differs, and at the first kept message from there on each field that differs,
with both values and the difference.

Messages are compared as `msgspec.to_builtins` dicts without `compute_ms` (a
wall-clock duration, different on every run).
"""

from __future__ import annotations

import hashlib
import lzma
import math
from pathlib import Path

import msgspec

VERSION = 1
DENSE_EVERY = 10  # sim/state and pilot/control: one in ten kept whole (1 s at 10 Hz)
DENSE = ("sim/state", "pilot/control")
DIGEST_BYTES = 4
MAX_FIELDS = 8  # fields listed per differing message


def as_dict(m) -> dict:
    d = m if isinstance(m, dict) else msgspec.to_builtins(m)
    d = dict(d)
    d.pop("compute_ms", None)
    return d


def _encoded(d: dict) -> bytes:
    return msgspec.json.encode(d, order="sorted")


def take(messages: dict[str, list]) -> dict:
    """The lock of a flight's messages by topic."""
    topics = {}
    for topic, msgs in messages.items():
        ds = [as_dict(m) for m in msgs]
        every = DENSE_EVERY if topic in DENSE else 1
        h = hashlib.sha256()
        digests = bytearray()
        for d in ds:
            b = _encoded(d)
            h.update(b)
            digests += hashlib.blake2b(b, digest_size=DIGEST_BYTES).digest()
        kept = [[i, d] for i, d in enumerate(ds) if i % every == 0 or i == len(ds) - 1]
        topics[topic] = {
            "count": len(ds),
            "sha256": h.hexdigest(),
            "digests": bytes(digests),
            "kept": kept,
        }
    return {"version": VERSION, "topics": topics}


def save(path: Path, lock: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(lzma.compress(msgspec.msgpack.encode(lock), preset=9))


def load(path: Path) -> dict:
    return msgspec.msgpack.decode(lzma.decompress(Path(path).read_bytes()))


def _same(a, b) -> bool:
    """Equal as the lock hashes them (a NaN equals a NaN)."""
    return msgspec.json.encode(a, order="sorted") == msgspec.json.encode(b, order="sorted")


def _time(d: dict) -> str:
    t = d.get("t_ns")
    return f" (t = {t * 1e-9:.1f} s)" if isinstance(t, int) else ""


def _value_diff(want, got, path: str, out: list[str]) -> None:
    """Append a line per differing leaf (the first element of a list that differs)."""
    if len(out) >= MAX_FIELDS:
        return
    if isinstance(want, dict) and isinstance(got, dict):
        for k in sorted(set(want) | set(got)):
            if k not in got or k not in want:
                out.append(f"{path}{k}: {'missing' if k not in got else 'not in the lock'}")
            elif not _same(want[k], got[k]):
                _value_diff(want[k], got[k], f"{path}{k}", out)
        return
    if isinstance(want, list) and isinstance(got, list):
        if len(want) != len(got):
            out.append(f"{path}: {len(got)} elements, the lock {len(want)}")
            return
        for i, (w, g) in enumerate(zip(want, got)):
            if not _same(w, g):
                _value_diff(w, g, f"{path}[{i}]", out)
                return
        return
    line = f"{path}: got {got!r}, the lock {want!r}"
    if isinstance(want, (int, float)) and isinstance(got, (int, float)):
        if not isinstance(want, bool) and math.isfinite(want) and math.isfinite(got):
            line += f", difference {got - want:+.3g}"
    out.append(line)


def field_differences(want, got) -> list[str]:
    """Each differing field of two values (dicts, lists, numbers), with both values."""
    out: list[str] = []
    _value_diff(want, got, "", out)
    return out


def differences(lock: dict, messages: dict[str, list]) -> list[str]:
    """What differs between a flight's messages and its lock, in words; [] if nothing."""
    out = []
    for topic, want in lock["topics"].items():
        ds = [as_dict(m) for m in messages.get(topic, [])]
        digests = [hashlib.blake2b(_encoded(d), digest_size=DIGEST_BYTES).digest() for d in ds]
        wd = want["digests"]
        locked = [wd[i : i + DIGEST_BYTES] for i in range(0, len(wd), DIGEST_BYTES)]
        first = next(
            (i for i, (a, b) in enumerate(zip(locked, digests)) if a != b),
            None if len(ds) == want["count"] else min(len(ds), want["count"]),
        )
        if first is None:
            h = hashlib.sha256()
            for d in ds:
                h.update(_encoded(d))
            if h.hexdigest() != want["sha256"]:
                out.append(f"{topic}: the hash differs, every message's digest agrees")
            continue
        head = f"{topic}: {len(ds)} messages, the lock {want['count']}; "
        if first >= min(len(ds), want["count"]):
            out.append(head + f"the first {first} agree")
            continue
        head += f"message #{first}{_time(ds[first])} is the first that differs"
        kept = [
            (i, d) for i, d in want["kept"] if i >= first and i < len(ds) and not _same(ds[i], d)
        ]
        if not kept:
            out.append(head + " (no kept message from there on differs)")
            continue
        i, d = kept[0]
        fields = field_differences(d, ds[i])
        at = "" if i == first else f"; kept message #{i}{_time(d)}"
        out.append(head + at + ":\n    " + "\n    ".join(fields))
    for topic in sorted(set(messages) - set(lock["topics"])):
        out.append(f"{topic}: {len(messages[topic])} messages, not in the lock")
    return out
