"""An observer on another host: a zenoh client that holds the token `alive/observer/<id>`,
watches a session and, when the sim's last state has come (or on SIGTERM), prints one
JSON line of what it saw: the count of each topic, the sim's last status, its events.
As they come, each sim/status (`{"status": ...}`) and sim/event (`{"event": ...}`) is a
JSON line of its own, for a test that follows the session live.

    python -m tests.system.watch --session ID --router EP [--lease-ms MS]
"""

from __future__ import annotations

import argparse
import collections
import json
import signal
import threading

import msgspec

from contract import bus
from contract import messages as M


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--session", required=True)
    ap.add_argument("--router", required=True)
    ap.add_argument("--lease-ms", type=int)
    a = ap.parse_args()
    bus.use_router(a.router)
    z = bus.open_session(lease_ms=a.lease_ms)
    counts: collections.Counter = collections.Counter()
    seen = {"status": None, "events": []}
    done = threading.Event()
    out_lock = threading.Lock()  # zenoh's callbacks run on several threads

    def say(doc):
        with out_lock:
            print(json.dumps(doc), flush=True)

    def on(sample):
        key = M.topic_of_key(sample.key_expr)
        if key is None or key[1] not in M.TOPICS:
            return
        topic = key[1]
        counts[topic] += 1
        try:
            msg = M.decode(topic, sample.payload.to_bytes())
        except M.MessageError:
            counts[f"{topic} refused"] += 1
            return
        if topic == "sim/status":
            seen["status"] = msgspec.to_builtins(msg)
            say({"status": seen["status"]})
        elif topic == "sim/event":
            seen["events"].append(msg.event)
            say({"event": msgspec.to_builtins(msg)})
        elif topic == "sim/state" and msg.phase == "ended":
            done.set()

    sub = z.declare_subscriber(f"{M.PREFIX}/{a.session}/**", on)
    token = z.liveliness().declare_token(M.alive_key(a.session, "observer", "watch"))
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    say({"watching": a.session})
    while not done.wait(0.2):
        pass
    say({"summary": {"counts": dict(counts), **seen}})
    token.undeclare()
    sub.undeclare()
    z.close()


if __name__ == "__main__":
    main()
