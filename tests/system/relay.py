"""A TCP relay that holds every chunk it forwards for a delay: a slow link, where the
kernel has no netem.

    python -m tests.system.relay LISTEN_HOST:PORT UPSTREAM_HOST:PORT --delay-ms 20 --jitter-ms 5

Each connection accepted is relayed to a fresh connection upstream; in both
directions each chunk read is written after delay ± jitter (uniform), never
before the chunk before it (a TCP stream stays in order). Prints `relay ready`
once it listens; on SIGTERM prints one JSON line: the chunks relayed and the
delays applied (mean, min, max in ms).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import signal
import time


class Relay:
    def __init__(self, upstream: tuple[str, int], delay_s: float, jitter_s: float):
        self.upstream = upstream
        self.delay_s = delay_s
        self.jitter_s = jitter_s
        self.delays: list[float] = []

    async def _pump(self, reader, writer) -> None:
        queue: asyncio.Queue = asyncio.Queue()

        async def send():
            while True:
                item = await queue.get()
                if item is None:
                    break
                due, data = item
                wait = due - time.monotonic()
                if wait > 0:
                    await asyncio.sleep(wait)
                writer.write(data)
                await writer.drain()
            writer.close()

        sender = asyncio.create_task(send())
        last_due = 0.0
        try:
            while data := await reader.read(65536):
                now = time.monotonic()
                due = max(now + random.uniform(-1, 1) * self.jitter_s + self.delay_s, last_due)
                last_due = due
                self.delays.append(due - now)
                queue.put_nowait((due, data))
        except (ConnectionError, OSError):
            pass
        queue.put_nowait(None)
        try:
            await sender
        except (ConnectionError, OSError):
            pass

    async def handle(self, reader, writer) -> None:
        try:
            up_r, up_w = await asyncio.open_connection(*self.upstream)
        except OSError:
            writer.close()
            return
        await asyncio.gather(self._pump(reader, up_w), self._pump(up_r, writer))

    def report(self) -> dict:
        d = self.delays or [0.0]
        return {
            "chunks": len(self.delays),
            "delay_mean_ms": 1e3 * sum(d) / len(d),
            "delay_min_ms": 1e3 * min(d),
            "delay_max_ms": 1e3 * max(d),
        }


def _hostport(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


async def _main(a) -> None:
    relay = Relay(_hostport(a.upstream), a.delay_ms / 1e3, a.jitter_ms / 1e3)
    host, port = _hostport(a.listen)
    server = await asyncio.start_server(relay.handle, host, port)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    print("relay ready", flush=True)
    await stop.wait()
    server.close()
    print(json.dumps(relay.report()), flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("listen")
    ap.add_argument("upstream")
    ap.add_argument("--delay-ms", type=float, default=20.0)
    ap.add_argument("--jitter-ms", type=float, default=5.0)
    asyncio.run(_main(ap.parse_args()))
