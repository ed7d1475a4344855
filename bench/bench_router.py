"""What a router and a Foxglove client cost: `python -m bench router`.

- the round trip of a 200-byte message and its echo between two processes' sessions:
  peer to peer (the baseline), through `reentry router`, and through it with the
  credentials and the ACL of `reentry secure-setup` (TLS, and every judged message
  read back from zenoh's trace to count the drops);
- foxglove-sdk's `Channel.log` of a 2 KB message with no client (the baseline) and
  with a client that subscribed and never reads: it must not block (the server keeps
  a bounded backlog per client and drops the oldest).
"""

from __future__ import annotations

import asyncio
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time

import foxglove
import websockets

from bench.common import Row, machine_line, print_table
from contract import bus
from contract import messages as M
from reentry import security

STATE, CONTROL = (M.TOPICS[t].key("bench") for t in ("sim/state", "pilot/control"))
ROUND_TRIPS = 1000
LOGS = 20_000
PY = sys.executable


def _router(ep: str, config: str | None) -> subprocess.Popen:
    cmd = [PY, "-m", "reentry.cli", "router", "--listen", ep]
    cmd += ["--zenoh-config", config] if config else []
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    p.stdout.readline()  # its endpoints: it listens
    return p


def _pair(make):
    """Two sessions from make(role), the second echoing what the first puts."""
    a, b = make("sim"), make("pilot")
    got = threading.Event()
    b.declare_subscriber(
        STATE,
        lambda s: b.put(CONTROL, s.payload.to_bytes()),
    )
    a.declare_subscriber(CONTROL, lambda s: got.set())
    time.sleep(1.0)
    return a, b, got


def round_trips_ms(make) -> tuple[float, float]:
    """(p50, p99) ms of ROUND_TRIPS echoes, one at a time."""
    a, b, got = _pair(make)
    payload = b"x" * 200
    rts = []
    try:
        for _ in range(ROUND_TRIPS):
            got.clear()
            t = time.perf_counter()
            a.put(STATE, payload)
            if got.wait(2.0):
                rts.append(time.perf_counter() - t)
            time.sleep(0.001)
    finally:
        a.close()
        b.close()
    rts.sort()
    return 1e3 * rts[len(rts) // 2], 1e3 * rts[int(0.99 * len(rts))]


def _through(ep, creds=None):
    def make(role):
        os.environ[bus.ROUTER_ENV] = ep
        try:
            return bus.open_session(zenoh_config=f"{creds}/{role}.json5" if creds else None)
        finally:
            os.environ.pop(bus.ROUTER_ENV, None)

    return make


def _peers():
    a_ep, b_ep = bus.free_tcp_endpoint(), bus.free_tcp_endpoint()
    eps = {"sim": ([a_ep], [b_ep]), "pilot": ([b_ep], [a_ep])}
    return lambda role: bus.open_session(*eps[role])


def log_us(stalled: bool) -> tuple[float, float]:
    """(p50, p99) µs of Channel.log with no client, or with one that never reads."""
    ctx = foxglove.Context()
    server = foxglove.start_server(host="127.0.0.1", port=0, context=ctx)
    ch = foxglove.Channel("bench", schema={"type": "object"}, message_encoding="json", context=ctx)
    data = json.dumps({"d": "x" * 2000}).encode()

    async def run():
        ws = None
        if stalled:
            sock = socket.socket()
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            sock.connect(("127.0.0.1", server.port))
            ws = await websockets.connect(
                f"ws://127.0.0.1:{server.port}",
                sock=sock,
                subprotocols=["foxglove.sdk.v1"],
                max_queue=1,
            )
            await ws.recv()
            adv = json.loads(await ws.recv())
            sub = {
                "op": "subscribe",
                "subscriptions": [{"id": 1, "channelId": adv["channels"][0]["id"]}],
            }
            await ws.send(json.dumps(sub))
            await asyncio.sleep(0.3)
        times = []
        for _ in range(LOGS):
            t = time.perf_counter()
            ch.log(data)
            times.append(time.perf_counter() - t)
        if ws is not None:
            ws.transport.abort()
        return times

    times = sorted(asyncio.run(run()))
    server.stop()
    return 1e6 * times[len(times) // 2], 1e6 * times[int(0.99 * len(times))]


def main() -> None:
    print(machine_line())
    rows: list[Row] = []
    base50, base99 = round_trips_ms(_peers())
    rows.append(Row("round trip peer to peer, p50 (baseline)", base50, "ms", "baseline"))
    rows.append(Row("  p99", base99, "ms"))
    ep = bus.free_tcp_endpoint()
    r = _router(ep, None)
    try:
        p50, p99 = round_trips_ms(_through(ep))
    finally:
        r.kill()
        r.wait()
    rows.append(Row("through reentry router, p50", p50, "ms", f"{p50 / base50:.2f}x peer to peer"))
    rows.append(Row("  p99", p99, "ms"))
    with tempfile.TemporaryDirectory(prefix="bench-router-") as tmp:
        security.setup(tmp)
        ep = bus.free_tcp_endpoint().replace("tcp/", "tls/")
        r = _router(ep, f"{tmp}/router.json5")
        try:
            s50, s99 = round_trips_ms(_through(ep, tmp))
        finally:
            r.kill()
            r.wait()
    rows.append(
        Row(
            "through it with TLS + ACL, drops counted, p50",
            s50,
            "ms",
            f"{s50 / p50:.2f}x the plain router",
            "≤ 3x the plain router",
            s50 <= 3 * p50,
        )
    )
    rows.append(Row("  p99", s99, "ms"))
    l50, l99 = log_us(stalled=False)
    rows.append(Row("Foxglove Channel.log 2 KB, no client, p50 (baseline)", l50, "µs", "baseline"))
    rows.append(Row("  p99", l99, "µs"))
    t50, t99 = log_us(stalled=True)
    rows.append(
        Row(
            f"beside a client that never reads ({LOGS} × 2 KB), p99",
            t99,
            "µs",
            f"{t99 / l99:.2f}x no client",
            "≤ 10x no client: never blocks",
            t99 <= 10 * l99,
        )
    )
    rows.append(Row("  p50", t50, "µs"))
    print_table(
        "router and Foxglove",
        rows,
        [f"{ROUND_TRIPS} echoes of 200 B, one at a time; a router on this host's loopback"],
    )


if __name__ == "__main__":
    main()
