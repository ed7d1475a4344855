"""Read a flight log back: decoded messages, also from a file whose writer was killed.

    for topic, log_time, msg in read_mcap("flight.mcap"):
        ...

A complete file (footer and summary present) is read with the seeking reader in
log_time order. A file without its footer (the recorder was killed) is read with
the streaming reader up to the last complete record (the recorder closes a chunk
every half second, so that is about all but the last half second); what was lost
is in the `ReadReport` and, unless `warn=False`, printed to stderr.
"""

from __future__ import annotations

import json
import os
import struct
import sys
from collections import Counter
from dataclasses import dataclass, field
from typing import Iterable, Iterator

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from contract import messages as m
from flightlog import upgrade

MAGIC = b"\x89MCAP0\r\n"
# what a truncated chunk can raise besides McapError (short reads parse as garbage)
_TRUNCATION_ERRORS = (
    McapError,
    struct.error,
    EOFError,
    ValueError,
    IndexError,
    KeyError,
    OSError,
    MemoryError,
)
try:  # a truncated zstd frame
    import zstandard

    _TRUNCATION_ERRORS += (zstandard.ZstdError,)
except ImportError:  # pragma: no cover
    pass


@dataclass
class ReadReport:
    path: str
    complete: bool = True  # footer present, every record read
    messages: int = 0  # yielded
    by_topic: Counter = field(default_factory=Counter)
    undecodable: Counter = field(default_factory=Counter)  # topic → messages refused by decode
    refusals: dict = field(default_factory=dict)  # topic → the first refusal's reason
    upgraded: Counter = field(default_factory=Counter)  # (topic, from_version) → messages
    error: str | None = None  # why reading stopped early
    file_bytes: int = 0
    good_bytes: int = 0  # up to the end of the last complete record read
    corrupt: bool = False  # the file is whole but a record in it is not
    first_log_time: int | None = None
    last_log_time: int | None = None

    def skipped(self) -> str:
        """One line: the messages refused by decode, by topic, with the first reason."""
        if not self.undecodable:
            return "no message refused"
        return f"{self.path}: skipped messages that do not decode: " + "; ".join(
            f"{t} {n} ({self.refusals.get(t, '?')})" for t, n in self.undecodable.items()
        )

    def lost(self) -> str:
        """One line: what was recovered and what could not be read."""
        if self.complete:
            return "nothing lost"
        span = ""
        if self.first_log_time is not None:
            span = f" ({(self.last_log_time - self.first_log_time) / 1e9:.1f} s of log time)"
        if self.corrupt:
            return (
                f"{self.path}: corrupt ({self.error}): recovered the {self.messages} "
                f"messages{span} before the damage; the rest of the file is lost"
            )
        tail = self.file_bytes - self.good_bytes
        return (
            f"{self.path}: no footer (writer killed?): recovered {self.messages} messages"
            f"{span} from the complete records; "
            + (
                f"an incomplete last record of {tail} bytes is lost"
                if tail
                else "the file ends on a record boundary"
            )
            + f"; whatever the writer had not flushed yet is lost ({self.error})"
        )


def _complete(path: str) -> bool:
    size = os.path.getsize(path)
    if size < 2 * len(MAGIC):
        return False
    with open(path, "rb") as f:
        f.seek(-len(MAGIC), os.SEEK_END)
        return f.read(len(MAGIC)) == MAGIC


def _decoder(topic: str, channel, schema, report: ReadReport):
    """bytes → value: our messages as msgspec Structs (older schema versions upgraded,
    see upgrade.py), other JSON as dicts, the rest bytes."""
    if topic in m.TOPICS and schema is not None and schema.encoding == "jsonschema":

        def ours(data):
            msg, old = upgrade.decode(topic, data)
            if old is not None:
                report.upgraded[(topic, old)] += 1
            return msg

        return ours
    if channel.message_encoding == "json":
        return json.loads
    return bytes


def _records(path: str, topics, report: ReadReport, order: str):
    """(schema, channel, message) records, recovering a truncated file."""
    report.file_bytes = os.path.getsize(path)
    if _complete(path):
        with open(path, "rb") as f:
            reader = SeekingReader(f, validate_crcs=True)
            try:
                summary = reader.get_summary()
            except _TRUNCATION_ERRORS as e:
                summary = None
                report.error = f"summary unreadable: {type(e).__name__}: {e}"
            if summary is not None:
                n = 0
                try:
                    for item in reader.iter_messages(
                        topics=topics, log_time_order=(order == "log_time")
                    ):
                        n += 1
                        yield item
                except _TRUNCATION_ERRORS as e:
                    # a corrupt chunk in a closed file: what came before it is good
                    report.complete = False
                    report.corrupt = True
                    report.error = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                    if n:
                        return
                else:
                    report.good_bytes = report.file_bytes
                    return
    report.complete = False
    got = []
    wanted = set(topics) if topics is not None else None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, validate_crcs=True).records:
                report.good_bytes = f.tell()  # records of a chunk come once it is whole
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        raise McapError(f"message on unknown channel {rec.channel_id}")
                    if wanted is not None and ch.topic not in wanted:
                        continue
                    item = (schemas.get(ch.schema_id), ch, rec)
                    if order == "log_time":
                        got.append(item)
                    else:
                        yield item
        except _TRUNCATION_ERRORS as e:
            report.error = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        else:
            report.error = report.error or "no footer"
    if order == "log_time":
        got.sort(key=lambda r: r[2].log_time)
        yield from got


def read_mcap(
    path: str,
    topics: Iterable[str] | str | None = None,
    *,
    report: ReadReport | None = None,
    order: str = "log_time",
    warn: bool = True,
    publish_time: bool = False,
) -> Iterator[tuple]:
    """(topic, log_time, message) of a flight log.

    topics: None for every topic of contract.messages (what a replay needs), or the
    channels to read (e.g. "foxglove/vehicle": JSON → dict; "sim/state/rejected":
    bytes). Our topics decode to their msgspec Structs; a message that does not
    decode is skipped and counted in report.undecodable. order: "log_time" or
    "file" (as written). Pass a ReadReport to learn what was recovered and lost.
    publish_time=True: (topic, log_time, publish_time, message) instead."""
    if order not in ("log_time", "file"):
        raise ValueError(f"order must be 'log_time' or 'file', not {order!r}")
    report = report if report is not None else ReadReport(path)
    report.path = path
    if isinstance(topics, str):
        topics = [topics]
    wanted = list(topics) if topics is not None else list(m.TOPICS)
    decoders: dict[int, object] = {}
    try:
        for schema, channel, msg in _records(path, wanted, report, order):
            dec = decoders.get(channel.id)
            if dec is None:
                dec = decoders[channel.id] = _decoder(channel.topic, channel, schema, report)
            try:
                value = dec(msg.data)
            except (m.MessageError, ValueError) as e:
                report.undecodable[channel.topic] += 1
                report.refusals.setdefault(channel.topic, str(e)[:300])
                continue
            report.messages += 1
            report.by_topic[channel.topic] += 1
            if report.first_log_time is None or msg.log_time < report.first_log_time:
                report.first_log_time = msg.log_time
            if report.last_log_time is None or msg.log_time > report.last_log_time:
                report.last_log_time = msg.log_time
            if publish_time:
                yield channel.topic, msg.log_time, msg.publish_time, value
            else:
                yield channel.topic, msg.log_time, value
    finally:
        if warn and not report.complete:
            print(f"read_mcap: {report.lost()}", file=sys.stderr)
        if warn and report.undecodable:
            print(f"read_mcap: {report.skipped()}", file=sys.stderr)


def read_metadata(path: str) -> dict[str, dict[str, str]]:
    """The metadata records by name (the last one of a name wins), truncated files too."""
    out: dict[str, dict[str, str]] = {}
    if _complete(path):
        try:
            with open(path, "rb") as f:
                for md in SeekingReader(f).iter_metadata():
                    out[md.name] = dict(md.metadata)
            return out
        except _TRUNCATION_ERRORS:
            out.clear()
    with open(path, "rb") as f:
        try:
            for md in NonSeekingReader(f, validate_crcs=True).iter_metadata():
                out[md.name] = dict(md.metadata)
        except _TRUNCATION_ERRORS:
            pass
    return out
