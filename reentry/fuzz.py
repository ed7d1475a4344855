"""Hostile input for a session: `reentry fuzz`, and the generator the fuzz tests use.

`hostile(topic, rng)` yields payloads that no node may take, in these classes:
random bytes, truncated and invalid JSON, wrong types, NaN and ±inf,
huge values, oversized payloads, old and future schema versions. Besides those,
`reentry fuzz` sends well-formed messages to another session (no node may even
see them) and well-formed `pilot/control` and `sim/command` from a peer that
does not hold control authority (the sim must refuse and count them).

A valid message of each topic is built from its msgspec type, so that every
field of the contract gets its turn at being broken.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import threading
import time

import msgspec
import numpy as np
import zenoh

from contract import bus
from contract import messages as M
from contract.node import Node, NodeConfig

CLASSES = (
    "random_bytes",
    "truncated_json",
    "invalid_json",
    "wrong_type",
    "non_finite",
    "huge",
    "oversized",
    "old_schema",
    "future_schema",
)
# what a class must be refused as (any of), by contract.messages.decode
EXPECTED_REASONS = {
    "random_bytes": {"malformed_json", "wrong_type"},
    "truncated_json": {"malformed_json"},
    "invalid_json": {"malformed_json", "wrong_type"},
    "wrong_type": {"wrong_type"},
    "non_finite": {"malformed_json", "wrong_type"},
    "huge": {"out_of_range", "wrong_type"},
    "oversized": {"oversized"},
    "old_schema": {"schema_version"},
    "future_schema": {"schema_version"},
}
_INVALID_JSON = (
    b"",
    b"{",
    b"}",
    b"[",
    b"nul",
    b"{'a': 1}",
    b'{"a":}',
    b'{"a" 1}',
    b"\xff\xfe",
    b'{"schema_version": 1,}',
    b"[1, 2",
    b'"unterminated',
    b"{}}",
    b"NaN",
)


def _sample_value(t):
    """A valid value of a msgspec.inspect type, the simplest one."""
    ti = msgspec.inspect
    if isinstance(t, ti.UnionType):
        non_none = [x for x in t.types if not isinstance(x, ti.NoneType)]
        return _sample_value(non_none[0]) if non_none else None
    if isinstance(t, ti.LiteralType):
        return t.values[0]
    if isinstance(t, ti.BoolType):
        return False
    if isinstance(t, ti.IntType):
        return 1
    if isinstance(t, ti.FloatType):
        return 1.0
    if isinstance(t, ti.StrType):
        return "x"
    if isinstance(t, (ti.ListType, ti.TupleType, ti.VarTupleType)):
        return []
    if isinstance(t, ti.DictType):
        return {}
    raise TypeError(f"no sample for {t!r}")


def sample(topic: str) -> dict:
    """A valid message of `topic` as a dict (every field present; a fresh copy)."""
    return dict(_sample(topic))


@functools.cache
def _sample(topic: str) -> dict:
    tp = M.TOPICS[topic]
    info = msgspec.inspect.type_info(tp.type)
    d = {f.name: _sample_value(f.type) for f in info.fields}
    d["schema_version"] = tp.version
    M.decode(topic, json.dumps(d).encode())  # the sample itself must be valid
    return d


@functools.cache
def _fields(topic: str):
    return msgspec.inspect.type_info(M.TOPICS[topic].type).fields


def hostile(topic: str, rng: np.random.Generator, cls: str | None = None) -> tuple[str, bytes]:
    """(class, payload): one payload of `topic` that decode must refuse."""
    cls = cls or CLASSES[rng.integers(len(CLASSES))]
    base = sample(topic)
    ti = msgspec.inspect
    if cls == "random_bytes":
        return cls, rng.bytes(int(rng.integers(1, 512)))
    if cls == "truncated_json":
        full = json.dumps(base).encode()
        return cls, full[: int(rng.integers(1, len(full) - 1))]
    if cls == "invalid_json":
        return cls, _INVALID_JSON[rng.integers(len(_INVALID_JSON))]
    if cls == "wrong_type":
        f = _fields(topic)[rng.integers(len(_fields(topic)))]
        bad = {
            ti.StrType: 12345,
            ti.BoolType: "yes",
            ti.IntType: "1",
            ti.FloatType: "1.0",
            ti.ListType: {"a": 1},
            ti.DictType: [1, 2],
            ti.LiteralType: "no-such-value",
        }
        base[f.name] = next((v for k, v in bad.items() if isinstance(f.type, k)), [[["x"]]])
        return cls, json.dumps(base).encode()
    numeric = [
        f.name
        for f in _fields(topic)
        if isinstance(f.type, (ti.FloatType, ti.IntType)) and f.name != "schema_version"
    ]
    if cls == "non_finite":
        if not numeric:
            return hostile(topic, rng, "wrong_type")
        base[numeric[rng.integers(len(numeric))]] = float(
            (np.nan, np.inf, -np.inf)[rng.integers(3)]
        )
        return cls, json.dumps(base, allow_nan=True).encode()  # NaN / Infinity tokens
    if cls == "huge":
        if not numeric:
            return hostile(topic, rng, "wrong_type")
        name = numeric[rng.integers(len(numeric))]
        base[name] = (1e308, -1e300, 1e16, 2**63, -(2**62) - 7, 2**80)[rng.integers(6)]
        return cls, json.dumps(base).encode()
    if cls == "oversized":
        base["padding"] = "x" * (M.MAX_PAYLOAD_BYTES + 1)
        return cls, json.dumps(base).encode()
    if cls == "old_schema":
        base["schema_version"] = M.TOPICS[topic].version - 1
        return cls, json.dumps(base).encode()
    if cls == "future_schema":
        base["schema_version"] = M.TOPICS[topic].version + int(rng.integers(1, 100))
        return cls, json.dumps(base).encode()
    raise ValueError(f"fuzz class {cls!r}: one of {', '.join(CLASSES)}")


def intruder_control(seq: int, step: int) -> bytes:
    """A well-formed control from a pilot that does not hold authority."""
    return M.encode(
        M.make(
            M.PilotControl,
            pilot_id="intruder",
            seq=seq,
            step=step,
            alpha_deg=0.0,
            bank_deg=80.0,
            jettison=True,
            source="fuzz",
        )
    )


def intruder_command(seq: int) -> bytes:
    action = ("pause", "reset", "stop", "handover")[seq % 4]
    return M.encode(
        M.make(M.SimCommand, action=action, pilot_id="intruder", seq=seq, target="intruder")
    )


def plan(count: int, seed: int = 0, topics=None):
    """The fuzz as a list of (key suffix or full key, class, payload), shuffled."""
    rng = np.random.default_rng(seed)
    topics = list(topics or M.TOPICS)
    out = []
    light = [c for c in CLASSES if c != "oversized"]
    for topic in topics:
        for i in range(count):
            # 1 in 100 oversized: each is 64 KiB on the wire, the rest are small
            cls = "oversized" if i % 100 == 99 else light[i % len(light)]
            out.append((topic, *hostile(topic, rng, cls)))
    # well-formed, but not ours to take
    for i in range(count // 10):
        out.append(("pilot/control", "no_authority", intruder_control(10**9 + i, -1)))
        out.append(("sim/command", "no_authority", intruder_command(i)))
        out.append(
            (
                "@other/pilot/control",
                "other_session",
                M.encode(
                    M.make(
                        M.PilotControl,
                        pilot_id="pilot-1",
                        seq=10**9 + i,
                        alpha_deg=0.0,
                        bank_deg=80.0,
                    )
                ),
            )
        )
    order = rng.permutation(len(out))
    return [out[i] for i in order]


def send(z, session: str, items, rate_per_s: float | None = None, progress=None) -> dict:
    """Put every item on the bus; returns counts by class."""
    counts: dict[str, int] = {}
    pubs = {}
    t0 = time.perf_counter()
    for n, (topic, cls, payload) in enumerate(items):
        key = (
            f"{M.PREFIX}/other-{session}/{topic[len('@other/') :]}"
            if topic.startswith("@other/")
            else M.TOPICS[topic].key(session)
        )
        pub = pubs.get(key)
        if pub is None:
            pub = pubs[key] = z.declare_publisher(
                key, congestion_control=zenoh.CongestionControl.BLOCK
            )
        pub.put(payload)
        counts[cls] = counts.get(cls, 0) + 1
        if rate_per_s:
            lag = (n + 1) / rate_per_s - (time.perf_counter() - t0)
            if lag > 0:
                time.sleep(lag)
        if progress and n % 1000 == 0:
            progress(n, len(items))
    for p in pubs.values():
        p.undeclare()
    return counts


def _wait_for_roles(z, session: str, roles, timeout_s: float) -> bool:
    """Until a liveliness token of each role is seen. Peers do not forward, so a token
    seen is a direct link up: nothing sent after this is lost to that node."""
    seen: set[str] = set()
    cond = threading.Condition()

    def on(sample):
        parts = str(sample.key_expr).split("/")
        if len(parts) >= 5:
            with cond:
                seen.add(parts[3])
                cond.notify_all()

    sub = z.liveliness().declare_subscriber(f"{M.PREFIX}/{session}/alive/**", on, history=True)
    try:
        with cond:
            return cond.wait_for(lambda: set(roles) <= seen, timeout_s)
    finally:
        sub.undeclare()


def add_args(ap) -> None:
    bus.add_bus_args(ap)
    ap.add_argument("--count", type=int, default=10_000, help="hostile messages per topic")
    ap.add_argument("--topic", action="append", help="only these topics (default: all)")
    ap.add_argument("--rate", type=float, help="messages per second (default: as fast as possible)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wait-s", type=float, default=1.0, help="let the links come up first")
    ap.add_argument(
        "--linger-s",
        type=float,
        default=2.0,
        help="keep the session open this long after the last message",
    )
    ap.add_argument(
        "--wait-for",
        default="sim",
        metavar="ROLES",
        help="first wait until nodes of these roles are seen, e.g. sim,pilot,recorder",
    )


def main(args) -> int:
    bad = [t for t in args.topic or () if t not in M.TOPICS]
    if bad:
        print(
            f"reentry fuzz: unknown topic {bad[0]!r}; topics: {', '.join(M.TOPICS)}",
            file=sys.stderr,
        )
        return 2
    items = plan(args.count, args.seed, args.topic)
    node = Node(
        NodeConfig.from_args(
            "fuzz", args, node_id=f"fuzz-{args.seed}", status=False, watch_sim=False, signals=False
        )
    ).open()
    z = node.z
    try:
        roles = [r for r in (args.wait_for or "").split(",") if r]
        if roles and not _wait_for_roles(z, args.session, roles, args.wait_s + 20.0):
            print(
                f"reentry fuzz: no {', '.join(roles)} in session {args.session!r}", file=sys.stderr
            )
            return 3
        time.sleep(args.wait_s)
        # a sim started with --wait-for fuzz holds t = 0 until now
        node.announce()
        counts = send(
            z,
            args.session,
            items,
            args.rate,
            progress=lambda n, total: print(
                f"\rfuzz {n}/{total}", end="", file=sys.stderr, flush=True
            ),
        )
        # closing the session drops what still waits in its transmit queues: the slowest
        # receiver (the recorder, writing every refused payload) lost the last ~40 of 93,000
        time.sleep(args.linger_s)
    finally:
        node.close()
    print(file=sys.stderr)
    print(json.dumps({"sent": len(items), "by_class": counts}))
    return 0


if __name__ == "__main__":
    _ap = argparse.ArgumentParser(prog="python -m reentry.fuzz")
    add_args(_ap)
    sys.exit(main(_ap.parse_args()))
