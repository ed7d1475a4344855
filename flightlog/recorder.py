"""`reentry record`: every topic of a session → an MCAP file (and Rerun, if asked).

    reentry record --session ID --mcap OUT [--rrd OUT] [--viewer spawn|web|URL]
                   [--listen EP] [--connect EP]

The recorder subscribes `reentry/<session>/**`. Zenoh's callback only queues the
raw sample with its wall-clock receive time; one writer thread decodes, writes
and feeds the Rerun views. It asks the queryable `sim/scenario` (again and
again until it answers: the sim may come up later) for the session epoch and the
scenario; messages that arrive before the answer wait in memory (at most
--scenario-wait-s, then the epoch is taken from the receive time of the first
message).

MCAP layout:
- one channel per topic (`sim/state`, ...), message encoding json, schema encoding
  jsonschema with `contract.messages.schema_of(topic)` (schema name = the type's name),
  payloads as received;
- `sim/scenario`: the ScenarioInfo the queryable answered, at log_time = epoch;
- `<topic>/rejected`: payloads that do not decode (or of unknown topics), as received
  (their first 4 KiB), schemaless, encoding application/octet-stream; counted by reason;
- `sim/event` also holds the events from before the recorder joined (asked of the sim's
  event history), so a restarted recorder's file says what happened while none ran;
- Foxglove well-known types for a map: `foxglove/vehicle` (foxglove.LocationFix from
  sim/state, ~5 Hz of sim time), `foxglove/destination` and `foxglove/footprint`
  (foxglove.GeoJSON), `foxglove/events` (foxglove.Log from sim/event);
- log_time = epoch_ns + t_ns of the message; messages without t_ns (pilot/control,
  sim/command, rejected payloads) take the t_ns of the last sim/state received;
  publish_time = wall-clock receive time;
- metadata `versions`, `scenario` (name, toml, seed, ...), and at the end `recorder`
  (counts per topic, rejected by reason, why it stopped).

Chunks are closed and the file flushed every `flush_s` (0.5 s), so a killed recorder
loses at most about that much (reader.read_mcap recovers the rest). SIGTERM and
SIGINT close the file cleanly. The recorder stops by itself after the sim says the
entry ended (sim/event end_of_entry, skip_out, ground_impact, timeout, or sim/state
phase "ended") or the sim's liveliness token goes, each followed by `quiet_s` of
quiet (or, if the sim keeps talking, after `end_grace_s`). It holds the token
reentry/<session>/alive/recorder/<id>.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import platform
import queue
import signal
import sys
import threading
import time
import traceback
from collections import Counter

import zenoh
from mcap.writer import CompressionType, Writer

from contract import bus
from contract import messages as m
from contract.node import Node, NodeConfig
from flightlog import END_EVENTS
from flightlog import foxglove as fx
from simnode.sources import sources_digest

REJECTED_ENCODING = "application/octet-stream"
REJECTED_KEEP_BYTES = 4096  # of a refused payload, the head is kept in <topic>/rejected
FOXGLOVE_TOPICS = fx.TOPICS
_DISTRIBUTIONS = {
    "reentry": "reentry",
    "zenoh": "eclipse-zenoh",
    "mcap": "mcap",
    "rerun": "rerun-sdk",
    "numpy": "numpy",
    "msgspec": "msgspec",
}


def versions() -> dict[str, str]:
    # physics: the hash of the model's sources, which `reentry resim` compares with its own
    out = {"python": platform.python_version(), "physics": sources_digest()}
    for name, dist in _DISTRIBUTIONS.items():
        try:
            out[name] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


class McapLog:
    """An MCAP file written as messages come: a channel per topic, registered on first
    use, chunked (zstd), closed chunk by chunk on flush()."""

    def __init__(self, path: str, session: str):
        self.path = path
        self.session = session
        self._f = open(path, "wb")
        self.w = Writer(self._f, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        self.w.start(profile="", library=f"reentry {versions()['reentry']} (mcap python)")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: Counter = Counter()
        self.counts: Counter = Counter()
        self.closed = False

    def _schema(self, name: str, schema: dict) -> int:
        sid = self._schemas.get(name)
        if sid is None:
            sid = self.w.register_schema(
                name=name, encoding="jsonschema", data=json.dumps(schema).encode()
            )
            self._schemas[name] = sid
        return sid

    def channel(self, topic: str) -> int:
        cid = self._channels.get(topic)
        if cid is not None:
            return cid
        if topic in m.TOPICS:
            t = m.TOPICS[topic]
            sid = self._schema(t.type.__name__, m.schema_of(topic))
            cid = self.w.register_channel(
                topic=topic,
                message_encoding="json",
                schema_id=sid,
                metadata={"zenoh_key": t.key(self.session), "schema_version": str(t.version)},
            )
        elif topic in FOXGLOVE_TOPICS:
            name = FOXGLOVE_TOPICS[topic]
            sid = self._schema(name, fx.SCHEMAS[name])
            cid = self.w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        else:
            cid = self.w.register_channel(
                topic=topic,
                message_encoding=REJECTED_ENCODING,
                schema_id=0,
                metadata={"note": "payloads refused by contract.messages.decode, as received"},
            )
        self._channels[topic] = cid
        return cid

    def add(self, topic: str, log_time: int, publish_time: int, data: bytes) -> None:
        cid = self.channel(topic)
        seq = self._seq[topic]
        self._seq[topic] = (seq + 1) & 0xFFFFFFFF
        self.w.add_message(
            channel_id=cid, log_time=log_time, data=data, publish_time=publish_time, sequence=seq
        )
        self.counts[topic] += 1

    def metadata(self, name: str, data: dict) -> None:
        self.w.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def flush(self) -> None:
        self.w.flush()

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.w.finish()
            self._f.close()


class Recorder:
    def __init__(
        self,
        session: str,
        mcap_path: str,
        *,
        listen=(),
        connect=(),
        rrd: str | None = None,
        viewer: str | None = None,
        node_id: str | None = None,
        quiet_s: float = 0.5,
        end_grace_s: float = 5.0,
        flush_s: float = 0.5,
        scenario_wait_s: float = 5.0,
        linger: bool = False,
        out=None,
        err=None,
        lease_ms: int | None = None,
    ):
        self.session = session
        self.mcap_path = mcap_path
        self.listen = list(listen or [])
        self.connect = list(connect or [])
        self.rrd = rrd
        self.viewer = viewer
        self.node_id = node_id or f"rec-{os.getpid()}"
        self.quiet_s = quiet_s
        self.end_grace_s = end_grace_s
        self.flush_s = flush_s
        self.scenario_wait_s = scenario_wait_s
        self.linger = linger
        self.lease_ms = lease_ms
        self.out = out or sys.stdout
        self.err = err or sys.stderr
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._stop = threading.Event()
        self.stop_reason: str | None = None
        self.error: BaseException | None = None
        # writer-thread state
        self._log: McapLog | None = None
        self._rerun = None
        self._views = None
        self.view_errors = 0
        self.scenario: m.ScenarioInfo | None = None
        self.epoch_ns: int | None = None
        self.epoch_source = "none"
        self._pending: list = []
        self._first_rx: float | None = None
        self._last_rx = time.monotonic()
        self._last_flush = time.monotonic()
        self._last_state_t = 0
        self._foxglove = fx.Derived()
        self._auto_reason: str | None = None
        self._auto_at = 0.0
        self._sims: set[str] = set()
        self._had_sim = False
        self.rejected: Counter = Counter()  # (topic, reason) → count
        self.rejected_bytes_cut = 0  # bytes of rejected payloads not kept
        self._events_seen: set[bytes] = set()
        self._t0 = time.monotonic()

    # -- zenoh threads: queue only --------------------------------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        self._q.put(("s", str(sample.key_expr), sample.payload.to_bytes(), time.time_ns()))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        self._q.put(("alive", str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    # -- control ---------------------------------------------------------------------
    def stop(self, reason: str = "stop requested") -> None:
        if self.stop_reason is None:
            self.stop_reason = reason
        self._stop.set()

    def say(self, text: str) -> None:
        print(text, file=self.out, flush=True)

    def warn(self, text: str) -> None:
        print(f"recorder: {text}", file=self.err, flush=True)

    def run(self) -> int:
        """Record until the entry ends, the sim goes, or stop(); 0 if the file was closed
        cleanly, 1 if the writer failed."""
        self._log = McapLog(self.mcap_path, self.session)
        node = writer = None
        try:
            self._log.metadata("versions", versions())
            if self.rrd or self.viewer:
                # here, not at the top: rerun and the kernels cost a recorder without
                # --rrd half a second, and a restarted recorder rejoins within a second
                from flightlog import views

                self._rerun = views.open_output(
                    f"{self.session}-{self.node_id}", rrd=self.rrd, viewer=self.viewer, say=self.say
                )
                if self._rerun is not None:
                    self._views = views.FlightViews(self._rerun.rec, live=self._rerun.live)
            # the recorder counts what it refuses in its log, and follows the sim itself:
            # it closes its file as soon as the sim goes
            node = Node(
                NodeConfig(
                    role="recorder",
                    node_id=self.node_id,
                    session=self.session,
                    listen=tuple(self.listen),
                    connect=tuple(self.connect),
                    lease_ms=self.lease_ms,
                    status=False,
                    watch_sim=False,
                    signals=False,
                )
            ).open()
            z = node.z
            prefix = f"{m.PREFIX}/{self.session}"
            sub = z.declare_subscriber(f"{prefix}/**", self._on_sample)
            alive = z.liveliness().declare_subscriber(
                m.alive_key(self.session, "sim", "*"), self._on_alive, history=True
            )
            node.announce()
            writer = threading.Thread(target=self._write_loop, name="mcap-writer", daemon=True)
            writer.start()
            self.say(f"recorder {self.node_id}: session {self.session!r} → {self.mcap_path}")
            self._query_scenario(z, writer)
            self._query_history(z, f"{prefix}/sim/event")
            while writer.is_alive():
                writer.join(0.2)
            if (
                self.linger
                and self._rerun is not None
                and self._rerun.child is not None
                and not self._stop.is_set()
            ):
                self.say(
                    f"flight recorded; the viewer keeps serving at {self._rerun.address} "
                    "until Ctrl-C"
                )
                while not self._stop.wait(0.5):
                    pass
            for obj in (sub, alive):
                try:
                    obj.undeclare()
                except Exception:  # noqa: BLE001 - closing anyway
                    pass
        finally:
            if writer is not None and writer.is_alive():
                self.stop("shutting down")
                writer.join(10)
            if not self._log.closed:  # the writer never ran (or is stuck)
                self._finish()
            if node is not None:
                node.close()
            if self._rerun is not None:
                self._rerun.close()
        self.say(self.summary())
        return 1 if self.error is not None else 0

    def summary(self) -> str:
        counts = self._log.counts if self._log else Counter()
        own = {t: n for t, n in counts.items() if t in m.TOPICS}
        parts = ", ".join(f"{t} {n}" for t, n in sorted(own.items()))
        rej = sum(self.rejected.values())
        rej_s = (
            ", ".join(f"{t} {r} {n}" for (t, r), n in sorted(self.rejected.items())) if rej else ""
        )
        return (
            f"recorded {sum(own.values())} messages ({parts or 'none'}) to {self.mcap_path} "
            f"in {time.monotonic() - self._t0:.1f} s; rejected {rej}"
            + (f" ({rej_s})" if rej else "")
            + f"; stopped: {self.stop_reason or 'unknown'}"
        )

    def _query_scenario(self, z: zenoh.Session, writer: threading.Thread) -> None:
        refused = []

        def on_refused(reason, detail):
            if not refused:
                self.warn(f"sim/scenario answer refused: {reason}: {detail}")
            refused.append(reason)

        got = bus.scenario_info(
            z,
            self.session,
            float("inf"),
            on_refused=on_refused,
            stop=lambda: self._stop.is_set() or not writer.is_alive(),
            with_payload=True,
        )
        if got is not None:
            info, data = got
            self._q.put(("scenario", info, data, time.time_ns()))

    def _query_history(self, z: zenoh.Session, key: str) -> None:
        """The events the sim published before we joined (a restarted recorder logs what
        happened while none was running: the loss of the one before it, among others).
        Duplicates of events also received live are dropped by the writer."""
        try:
            # every reply has the same key: without NONE, zenoh keeps only the last
            for reply in z.get(key, timeout=2.0, consolidation=zenoh.ConsolidationMode.NONE):
                if reply.ok is not None:
                    self._q.put(("s", key, reply.ok.payload.to_bytes(), time.time_ns()))
        except zenoh.ZError as e:
            self.warn(f"sim/event history query failed: {e}")

    # -- writer thread -----------------------------------------------------------------
    def _write_loop(self) -> None:
        try:
            self._loop()
        except BaseException as e:  # noqa: BLE001 - the file must still be closed
            self.error = e
            self.stop(f"error: {e!r}")
            traceback.print_exc(file=self.err)
        finally:
            try:
                self._finish()
            except BaseException as e:  # noqa: BLE001
                self.error = self.error or e
                traceback.print_exc(file=self.err)

    def _loop(self) -> None:
        q = self._q
        while True:
            try:
                item = q.get(timeout=0.05)
            except queue.Empty:
                item = None
            if item is not None:
                self._handle(item)
                for _ in range(2000):  # what is already waiting, then the timers
                    try:
                        self._handle(q.get_nowait())
                    except queue.Empty:
                        break
            now = time.monotonic()
            if (
                self.epoch_ns is None
                and self._first_rx is not None
                and now - self._first_rx >= self.scenario_wait_s
            ):
                self._fallback_epoch()
            if now - self._last_flush >= self.flush_s:
                if self.epoch_ns is not None:
                    self._log.flush()
                self._last_flush = now
            if self._views is not None and self._views.due():
                self._view(self._views.flush)
            if self._stop.is_set():
                while True:  # what arrived before the signal
                    try:
                        self._handle(q.get_nowait())
                    except queue.Empty:
                        break
                return
            # (the ended flight still waits for the sim/scenario answer, or the fallback)
            # (a sim that keeps talking after the end is cut off after end_grace_s)
            if (
                self._auto_reason is not None
                and (self.epoch_ns is not None or self._first_rx is None)
                and now - self._auto_at >= self.quiet_s
                and (now - self._last_rx >= self.quiet_s or now - self._auto_at >= self.end_grace_s)
            ):
                if self.stop_reason is None:  # not _stop: that one is for signals (--linger)
                    self.stop_reason = self._auto_reason
                return

    def _auto(self, reason: str) -> None:
        if self._auto_reason is None:
            self._auto_reason = reason
            self._auto_at = time.monotonic()

    def _handle(self, item) -> None:
        kind = item[0]
        if kind == "s":
            _, key, payload, recv_ns = item
            now = time.monotonic()
            self._last_rx = now
            if self._first_rx is None:
                self._first_rx = now
            tk = m.topic_of_key(key)
            name = tk[1] if tk else key
            msg = reason = None
            if name in m.TOPICS:
                try:
                    msg = m.decode(name, payload)
                except m.MessageError as e:
                    reason = e.reason
            else:
                reason = "unknown_topic"
            if name == "sim/event" and msg is not None:
                if payload in self._events_seen:  # live and from the history query
                    return
                self._events_seen.add(payload)
            t_ns = getattr(msg, "t_ns", None)
            if name == "sim/state" and msg is not None:
                self._last_state_t = t_ns
            if t_ns is None:
                t_ns = self._last_state_t
            rec = (name, payload, recv_ns, msg, t_ns, reason)
            if self.epoch_ns is None:
                self._pending.append(rec)
            else:
                self._write(rec)
            if msg is not None:
                if name == "sim/event" and msg.event in END_EVENTS:
                    self._auto(f"sim/event {msg.event}")
                elif name == "sim/state" and msg.phase == "ended":
                    self._auto("sim/state phase ended")
        elif kind == "scenario":
            self._on_scenario(*item[1:])
        elif kind == "alive":
            _, key, up = item
            if up:
                self._sims.add(key)
                self._had_sim = True
            else:
                self._sims.discard(key)
                if self._had_sim and not self._sims:
                    self._last_rx = time.monotonic()
                    self._auto(f"sim token {key.rsplit('/', 1)[-1]} gone")

    def _on_scenario(self, info: m.ScenarioInfo, data: bytes, recv_ns: int) -> None:
        if self.scenario is not None:
            return
        self.scenario = info
        if self.epoch_ns is None:
            self.epoch_ns, self.epoch_source = info.epoch_ns, "sim/scenario"
        elif self.epoch_ns != info.epoch_ns:
            self.warn(
                f"sim/scenario answered late: keeping the fallback epoch, "
                f"{(self.epoch_ns - info.epoch_ns) / 1e6:+.1f} ms off the sim's"
            )
        self._log.metadata(
            "scenario",
            {
                "name": info.name,
                "toml": info.toml,
                "seed": info.seed,
                "epoch_ns": info.epoch_ns,
                "planet": info.planet,
                "vehicle": info.vehicle,
                "session": self.session,
                "scenario_info": data.decode("utf-8", "replace"),
            },
        )
        self._log.add("sim/scenario", self.epoch_ns, recv_ns, data)
        for topic, payload in self._foxglove.scenario_info(info):
            self._log.add(topic, self.epoch_ns, recv_ns, payload)
        if self._views is not None:
            self._view(self._views.scenario, info)
        self._drain_pending()

    def _fallback_epoch(self) -> None:
        name, payload, recv_ns, msg, t_ns, reason = self._pending[0]
        self.epoch_ns, self.epoch_source = recv_ns - t_ns, "receive time (no sim/scenario answer)"
        self.warn(
            f"no answer from sim/scenario after {self.scenario_wait_s:g} s: log_time from "
            "the receive time of the first message"
        )
        self._drain_pending()

    def _drain_pending(self) -> None:
        pending, self._pending = self._pending, []
        for rec in pending:
            self._write(rec)

    def _write(self, rec) -> None:
        name, payload, recv_ns, msg, t_ns, reason = rec
        log_time = self.epoch_ns + t_ns
        lg = self._log
        if msg is None:
            # hostile input is evidence, but not worth 64 KiB a message: keep the head
            if len(payload) > REJECTED_KEEP_BYTES:
                self.rejected_bytes_cut += len(payload) - REJECTED_KEEP_BYTES
                payload = payload[:REJECTED_KEEP_BYTES]
            lg.add(f"{name}/rejected", log_time, recv_ns, payload)
            self.rejected[(name, reason)] += 1
            return
        lg.add(name, log_time, recv_ns, payload)
        for topic, derived in self._foxglove.message(name, msg, log_time):
            lg.add(topic, log_time, recv_ns, derived)
        if self._views is not None:
            self._view(self._views.log, name, msg, t_ns)

    def _view(self, fn, *args) -> None:
        """Rerun must never cost the MCAP: errors are counted, the first one printed."""
        try:
            fn(*args)
        except Exception:  # noqa: BLE001
            self.view_errors += 1
            if self.view_errors == 1:
                self.warn("Rerun view error (recording continues):\n" + traceback.format_exc())

    def _finish(self) -> None:
        lg = self._log
        if lg is None or lg.closed:
            return
        if self.epoch_ns is None and self._pending:
            self._fallback_epoch()
        if self._views is not None:
            self._view(self._views.close)
        lg.metadata(
            "recorder",
            {
                "session": self.session,
                "id": self.node_id,
                "epoch_ns": self.epoch_ns if self.epoch_ns is not None else "",
                "epoch_source": self.epoch_source,
                "scenario": self.scenario.name
                if self.scenario
                else "(no answer from sim/scenario)",
                "stopped": self.stop_reason or "",
                "counts": json.dumps(dict(lg.counts)),
                "rejected": json.dumps({f"{t} {r}": n for (t, r), n in self.rejected.items()}),
                "rejected_bytes_not_kept": self.rejected_bytes_cut,
                "rerun_view_errors": self.view_errors,
            },
        )
        lg.close()


def add_args(ap: argparse.ArgumentParser) -> None:
    """The arguments of `reentry record`."""
    bus.add_bus_args(ap)
    ap.add_argument("--mcap", required=True, metavar="OUT", help="MCAP file to write")
    ap.add_argument("--rrd", metavar="OUT", help="also write the Rerun views to this .rrd file")
    ap.add_argument(
        "--viewer",
        metavar="spawn|web|URL",
        help="also show the Rerun views: spawn the native viewer, serve the web "
        "viewer on 127.0.0.1 (prints its address), or send to a "
        "rerun+http://host:port/proxy URL",
    )
    ap.add_argument(
        "--id",
        dest="node_id",
        metavar="ID",
        help="recorder id in its liveliness token (default rec-<pid>)",
    )
    ap.add_argument(
        "--quiet-s",
        type=float,
        default=0.5,
        help="after the entry ended, stop once nothing arrived for this long",
    )
    ap.add_argument(
        "--end-grace-s",
        type=float,
        default=5.0,
        help="after the entry ended, stop after this long even if messages keep coming",
    )
    ap.add_argument(
        "--scenario-wait-s",
        type=float,
        default=5.0,
        help="hold messages this long for the sim/scenario answer, then take "
        "log_time from receive time",
    )
    ap.add_argument(
        "--linger",
        action="store_true",
        help="with --viewer web: keep serving after the flight until Ctrl-C",
    )


def main(args: argparse.Namespace) -> int:
    viewer = args.viewer
    if (
        viewer
        and viewer not in ("spawn", "web")
        and not viewer.startswith(("rerun://", "rerun+http://", "rerun+https://"))
    ):
        print(
            f"reentry record: --viewer {viewer!r}: expected spawn, web or a "
            "rerun+http://host:port/proxy URL",
            file=sys.stderr,
        )
        return 2
    for opt, path in (("--mcap", args.mcap), ("--rrd", args.rrd)):
        out_dir = os.path.dirname(os.path.abspath(path)) if path else None
        if out_dir and not os.path.isdir(out_dir):
            print(f"reentry record: {opt} {path}: no directory {out_dir}", file=sys.stderr)
            return 2
    rec = Recorder(
        args.session,
        args.mcap,
        listen=args.listen,
        connect=args.connect,
        rrd=args.rrd,
        viewer=viewer,
        node_id=args.node_id,
        quiet_s=args.quiet_s,
        end_grace_s=args.end_grace_s,
        scenario_wait_s=args.scenario_wait_s,
        linger=args.linger,
        lease_ms=args.lease_ms,
    )
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(
            sig, lambda s, f: rec.stop(f"signal {signal.Signals(s).name}")
        )
    try:
        return rec.run()
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)


if __name__ == "__main__":
    _ap = argparse.ArgumentParser(
        prog="reentry record",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_args(_ap)
    sys.exit(main(_ap.parse_args()))
