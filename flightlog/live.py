"""`reentry foxglove`: a live session into Foxglove, on foxglove-sdk's WebSocket server.

    reentry foxglove --session ID [--port 8765] [--bind 127.0.0.1] [--router EP | --connect EP]

Open Foxglove, "Open connection", Foxglove WebSocket, ws://HOST:PORT (the command prints
it), and import the layout `flightlog/foxglove_layout.json` (a map, plots, raw messages
and the events: the same layout opens an MCAP of `reentry record`).

The channels are those of the MCAP: each topic of ours under its own name with its JSON
schema (`contract.messages.schema_of`, encoding json), and `foxglove/vehicle`
(LocationFix), `foxglove/destination` and `foxglove/footprint` (GeoJSON),
`foxglove/events` (Log), built as the recorder builds them (`foxglove.Derived`).
log_time = the session's epoch + t_ns, as in the MCAP (the epoch from sim/scenario;
until the sim answers, the receive time).

Nothing here can slow the session: zenoh's callback only queues the sample (a full
queue drops and counts it, `node/status` "<topic> live_queue_full"), one thread
writes to the server, and the server keeps a bounded backlog per client (the oldest
message dropped first for a slow client; a vanished one is let go). It holds the
token `alive/foxglove/<id>` and stops when the sim is gone, or on SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import queue
import sys
import threading
import time

import foxglove

from contract import bus
from contract import messages as m
from contract.node import Node, NodeConfig
from flightlog import foxglove as fx

QUEUE_MAX = 5000  # samples waiting for the writer thread (~2 s of a 50 Hz session's all)
BACKLOG = 1024  # messages buffered per client by the server


class LiveServer:
    """Our topics and the Foxglove types on a WebSocket server, fed from a zenoh session."""

    def __init__(self, node: Node, host: str = "127.0.0.1", port: int = fx.DEFAULT_PORT):
        self.node = node
        self.session = node.session
        self.ctx = foxglove.Context()
        self.server = foxglove.start_server(
            name=f"reentry {self.session}",
            host=host,
            port=port,
            context=self.ctx,
            message_backlog_size=BACKLOG,
        )
        self.channels = {
            t: self._channel(t, m.TOPICS[t].type.__name__, m.schema_of(t)) for t in m.TOPICS
        }
        for t, name in fx.TOPICS.items():
            self.channels[t] = self._channel(t, name, fx.SCHEMAS[name])
        self.derived = fx.Derived()
        self.epoch_ns: int | None = None
        self._last_t_ns = 0
        self._queue: queue.Queue = queue.Queue(maxsize=QUEUE_MAX)
        self.sent = 0
        threading.Thread(target=self._write_loop, name="foxglove-writer", daemon=True).start()
        self._sub = node.z.declare_subscriber(f"{m.PREFIX}/{self.session}/**", self._on_sample)
        threading.Thread(target=self._ask_scenario, name="foxglove-scenario", daemon=True).start()

    def _channel(self, topic: str, name: str, schema: dict) -> foxglove.Channel:
        return foxglove.Channel(
            topic,
            schema=foxglove.Schema(
                name=name, encoding="jsonschema", data=json.dumps(schema).encode()
            ),
            message_encoding="json",
            context=self.ctx,
        )

    @property
    def port(self) -> int:
        return self.server.port

    def _on_sample(self, sample) -> None:
        # zenoh's thread: queue and return, never wait
        try:
            self._queue.put_nowait(
                (str(sample.key_expr), sample.payload.to_bytes(), time.time_ns())
            )
        except queue.Full:
            tk = m.topic_of_key(str(sample.key_expr))
            self.node.health.refuse(tk[1] if tk else "?", "live_queue_full")

    def _ask_scenario(self) -> None:
        info = bus.scenario_info(
            self.node.z, self.session, timeout_s=3600, stop=self.node.stop.is_set
        )
        if info is not None:
            self._queue.put(("scenario", info, time.time_ns()))

    def _write_loop(self) -> None:
        while True:
            key, payload, recv_ns = self._queue.get()
            if key == "scenario":
                self._on_scenario(payload)
                continue
            tk = m.topic_of_key(key)
            name = tk[1] if tk else None
            if name not in m.TOPICS:
                continue
            msg = self.node.health.decode(name, payload)
            if msg is None:
                continue
            t_ns = getattr(msg, "t_ns", None)
            if name == "sim/state":
                self._last_t_ns = t_ns
            if t_ns is None:
                t_ns = self._last_t_ns
            log_time = self.epoch_ns + t_ns if self.epoch_ns is not None else recv_ns
            self.channels[name].log(payload, log_time=log_time)
            for topic, data in self.derived.message(name, msg, log_time):
                self.channels[topic].log(data, log_time=log_time)
            self.sent += 1

    def _on_scenario(self, info: m.ScenarioInfo) -> None:
        self.epoch_ns = info.epoch_ns
        self.channels["sim/scenario"].log(m.encode(info), log_time=info.epoch_ns)
        for topic, data in self.derived.scenario_info(info):
            self.channels[topic].log(data, log_time=info.epoch_ns)

    def stop(self) -> None:
        self.server.stop()


def main(args) -> int:
    cfg = NodeConfig.from_args("foxglove", args, node_id=args.node_id)
    with Node(cfg) as node:
        try:
            live = LiveServer(node, args.bind, args.port)
        except RuntimeError as e:  # the port is taken, the address not ours
            print(
                f"reentry foxglove: cannot serve on {args.bind}:{args.port}: {e}", file=sys.stderr
            )
            return 2
        node.announce()
        print(
            f"reentry foxglove: session {node.session} on ws://{args.bind}:{live.port}", flush=True
        )
        try:
            while not node.stop.wait(0.5) and not node.sim_gone():
                pass
        finally:
            live.stop()
    return 0


def add_args(ap) -> None:
    bus.add_bus_args(ap)
    ap.add_argument(
        "--port",
        type=int,
        default=fx.DEFAULT_PORT,
        help="WebSocket port (default %(default)s; 0: any)",
    )
    ap.add_argument(
        "--bind",
        default="127.0.0.1",
        help="address to serve on (default %(default)s; 0.0.0.0 for other hosts)",
    )
    ap.add_argument("--node-id", default=None, help="its id in alive/foxglove/<id>")


if __name__ == "__main__":
    _ap = argparse.ArgumentParser(prog="reentry foxglove", description=__doc__.split("\n")[0])
    add_args(_ap)
    sys.exit(main(_ap.parse_args()))
