"""A client of a Foxglove WebSocket server (foxglove-sdk's), speaking its protocol with
the `websockets` package, for the system tests."""

import asyncio
import json
import socket
import struct
import time

import websockets

from contract import messages as M
from flightlog import foxglove as fx

SUBPROTOCOL = "foxglove.sdk.v1"  # the SDK 0.30 server's name of the Foxglove WebSocket protocol


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def connect(port, max_queue=64, stalled=False):
    """A client; stalled: it holds one message and reads no more, through a 4 KiB
    receive buffer (the server's writes to it back up at once)."""
    deadline = time.monotonic() + 60
    while True:
        sock = socket.socket()
        if stalled:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        try:
            sock.connect(("127.0.0.1", port))
            return await websockets.connect(
                f"ws://127.0.0.1:{port}",
                sock=sock,
                subprotocols=[SUBPROTOCOL],
                max_queue=1 if stalled else max_queue,
                max_size=None,
            )
        except OSError:
            sock.close()
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)


async def channels(ws) -> dict[str, dict]:
    """serverInfo, then the advertised channels by topic."""
    out = {}
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        msg = json.loads(await asyncio.wait_for(ws.recv(), 30))
        if msg["op"] == "advertise":
            out.update({c["topic"]: c for c in msg["channels"]})
            if set(M.TOPICS) | set(fx.TOPICS) <= set(out):
                return out
    raise AssertionError(f"advertised only {sorted(out)}")


async def subscribe(ws, chans, topics):
    subs = {i + 1: t for i, t in enumerate(topics)}
    await ws.send(
        json.dumps(
            {
                "op": "subscribe",
                "subscriptions": [{"id": i, "channelId": chans[t]["id"]} for i, t in subs.items()],
            }
        )
    )
    return subs


async def read(ws, subs, got, seconds):
    """Binary message data: opcode 1, subscription id (u32), log time (u64), payload."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            frame = await asyncio.wait_for(ws.recv(), max(0.05, end - time.monotonic()))
        except asyncio.TimeoutError:
            break
        if isinstance(frame, bytes) and frame[0] == 1:
            sid, log_time = struct.unpack_from("<IQ", frame, 1)
            got.append((subs[sid], log_time, time.monotonic(), frame[13:]))
