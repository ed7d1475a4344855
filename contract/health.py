"""What a node took off the bus and what it refused, published as node/status.

Every node but the sim (whose gate counts into sim/status) decodes its inputs
through `InputHealth.decode`: a payload that is not a valid message of its
topic is dropped and counted by topic and reason, never raised, and the counts
go out about once a second on `node/status` so that the recorder logs them
and anyone watching the session sees hostile or broken input as it happens.
"""

from __future__ import annotations

import collections
import sys
import threading
import time

import zenoh

from contract import messages as M

WARN_EVERY_S = 5.0  # stderr notes of refused input, at most this often per node


class InputHealth:
    def __init__(self, role: str, node_id: str, log=None):
        self.role = role
        self.node_id = node_id
        self.received = 0
        self.rejected_by_reason: collections.Counter = collections.Counter()
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._last_warn = -WARN_EVERY_S
        self._log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))

    @property
    def rejected(self) -> int:
        return sum(self.rejected_by_reason.values())

    def decode(self, topic: str, payload: bytes):
        """The message, or None (counted) if the payload is not one of `topic`."""
        with self._lock:
            self.received += 1
        try:
            return M.decode(topic, payload)
        except M.MessageError as e:
            self.refuse(topic, e.reason, str(e))
            return None

    def refuse(self, topic: str, reason: str, detail: str = "") -> None:
        with self._lock:
            self.rejected_by_reason[f"{topic} {reason}"] += 1
            now = time.monotonic()
            warn = now - self._last_warn >= WARN_EVERY_S
            if warn:
                self._last_warn = now
        if warn:
            self._log(
                f"{self.role}: refused {topic} ({reason}: {detail[:120]}); "
                f"{self.rejected} refused so far"
            )

    def status(self, detail: str = "") -> M.NodeStatus:
        with self._lock:
            return M.make(
                M.NodeStatus,
                role=self.role,
                node_id=self.node_id,
                uptime_s=time.monotonic() - self._t0,
                received=self.received,
                rejected=sum(self.rejected_by_reason.values()),
                rejected_by_reason=dict(self.rejected_by_reason),
                detail=detail,
            )


class StatusPublisher:
    """Puts `health.status()` on node/status every `period_s` from a daemon thread,
    and once more at close."""

    def __init__(self, z, session: str, health: InputHealth, period_s: float = 1.0):
        self.health = health
        self._pub = z.declare_publisher(
            M.TOPICS["node/status"].key(session), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period_s,), daemon=True)
        self._thread.start()

    def _run(self, period_s):
        while not self._stop.wait(period_s):
            self.publish()

    def publish(self):
        try:
            self._pub.put(M.encode(self.health.status()))
        except Exception:  # noqa: BLE001 - the session may be closing
            pass

    def close(self):
        self._stop.set()
        self.publish()
