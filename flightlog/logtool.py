"""A flight log as one object (`load`), and `reentry log info` / `reentry log export`.

    reentry log info FILE.mcap [--json]
    reentry log export FILE.mcap --topic sim/state (--csv OUT | --parquet OUT)

`load` reads every message of contract.messages in file order (the order the
recorder received them: a reset sends sim time back, so log_time order would
interleave the two flights), with its log and publish times, the metadata and
the scenario, and turns every way a file can be unreadable into one `LogError`
line. A truncated file (recorder killed) loads up to what was written and says
what was lost (`Flight.notes`). replay.py and resim.py start from it.

Export flattens a topic's messages to one row each: `log_time_ns`,
`publish_time_ns`, then the message's fields (nested values as JSON text).
CSV through the stdlib; Parquet through pyarrow (a dependency of rerun-sdk,
so always there).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from collections import Counter
from dataclasses import dataclass, field

import msgspec

from contract import messages as m
from flightlog import END_EVENTS, upgrade
from flightlog.reader import ReadReport, read_mcap, read_metadata


class LogError(Exception):
    """A flight log that cannot be used; str() is the one line to print."""


@dataclass
class Flight:
    path: str
    records: list  # (topic, log_time, publish_time, message), in file order
    report: ReadReport
    metadata: dict = field(default_factory=dict)
    scenario: m.ScenarioInfo | None = None
    session: str | None = None

    def of(self, topic: str) -> list:
        return [r[3] for r in self.records if r[0] == topic]

    def notes(self) -> list[str]:
        """What a user must know about this file: loss, refusals, upgrades."""
        out = []
        if not self.report.complete:
            out.append(self.report.lost())
        if self.report.undecodable:
            out.append(self.report.skipped())
        for (topic, ver), n in sorted(self.report.upgraded.items()):
            out.append(
                f"{n} {topic} messages upgraded from schema v{ver} to v{m.TOPICS[topic].version}"
            )
        return out


def load(path: str, topics=None) -> Flight:
    """The flight log at `path`, or LogError with the reason."""
    if not os.path.exists(path):
        raise LogError(f"{path}: no such file")
    if not os.path.isfile(path):
        raise LogError(f"{path}: not a file")
    if not os.access(path, os.R_OK):
        raise LogError(f"{path}: not readable (permissions)")
    report = ReadReport(path)
    try:
        records = list(
            read_mcap(path, topics, report=report, order="file", warn=False, publish_time=True)
        )
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e}") from None
    if not records:
        if report.error:
            raise LogError(f"{path}: not a readable MCAP flight log ({report.error})")
        if report.undecodable:
            raise LogError(f"{path}: no message could be read: {report.skipped()}")
        raise LogError(f"{path}: an MCAP file without reentry messages")
    meta = read_metadata(path)
    fl = Flight(path, records, report, meta)
    for t, _, _, msg in records:
        if t == "sim/scenario":
            fl.scenario = msg
            break
    if fl.scenario is None and "scenario_info" in meta.get("scenario", {}):
        try:
            fl.scenario, _ = upgrade.decode(
                "sim/scenario", meta["scenario"]["scenario_info"].encode()
            )
        except m.MessageError:
            pass
    fl.session = meta.get("recorder", {}).get("session") or meta.get("scenario", {}).get("session")
    return fl


# -- info ------------------------------------------------------------------------------------
def info(fl: Flight) -> dict:
    """Topics and counts, durations, scenario, clock, outcome, what was lost."""
    counts = Counter(r[0] for r in fl.records)
    states = fl.of("sim/state")
    sim_s = 0.0  # sim time flown and ticks, over every flight (resets)
    ticks = 0
    prev = None
    for s in states:
        if prev is not None and s.t_ns > prev.t_ns:
            sim_s += (s.t_ns - prev.t_ns) * 1e-9
        if prev is not None:
            ticks += s.step - prev.step if s.step >= prev.step else s.step
        prev = s
    pubs = [r[2] for r in fl.records]
    events = fl.of("sim/event")
    statuses = fl.of("sim/status")
    end = [e for e in events if e.event in END_EVENTS]
    if end:
        outcome = end[-1].event
    elif states and states[-1].phase == "ended":
        outcome = "ended"
    else:
        outcome = "unfinished (the log ends in flight)"
    sc = fl.scenario
    rec = fl.metadata.get("recorder", {})
    return {
        "file": fl.path,
        "complete": fl.report.complete,
        "notes": fl.notes(),
        "session": fl.session,
        "scenario": None
        if sc is None
        else {
            "name": sc.name,
            "planet": sc.planet,
            "vehicle": sc.vehicle,
            "rate_hz": sc.rate_hz,
            "dt_s": sc.dt_s,
            "seed": sc.seed,
            "destination": (
                [sc.destination_lat_deg, sc.destination_lon_deg]
                if sc.destination_lat_deg is not None
                else None
            ),
        },
        "clock": statuses[-1].clock if statuses else None,
        "topics": dict(sorted(counts.items())),
        "messages": len(fl.records),
        "steps": ticks,
        "sim_time_s": sim_s,
        "wall_time_s": (max(pubs) - min(pubs)) * 1e-9 if pubs else 0.0,
        "resets": sum(1 for e in events if e.event == "reset"),
        "paused_states": sum(1 for s in states if s.paused),
        "outcome": outcome,
        "final_state": None
        if not states
        else {
            "step": states[-1].step,
            "t_s": states[-1].t_ns * 1e-9,
            "alt_m": states[-1].alt_m,
            "speed_mps": states[-1].speed_mps,
            "lat_deg": states[-1].lat_deg,
            "lon_deg": states[-1].lon_deg,
        },
        "recorder_stopped": rec.get("stopped") or None,
        "versions": fl.metadata.get("versions", {}),
    }


def print_info(d: dict, out=None) -> None:
    p = lambda *a: print(*a, file=out or sys.stdout)
    p(f"file            {d['file']}" + ("" if d["complete"] else "   (INCOMPLETE)"))
    sc = d["scenario"]
    if sc:
        p(
            f"scenario        {sc['name']}: {sc['vehicle']} at {sc['planet']}, {sc['rate_hz']:g} Hz, "
            f"seed {sc['seed']}"
        )
    else:
        p("scenario        (not in the log)")
    p(f"session         {d['session'] or '?'}   clock {d['clock'] or '?'}")
    p(
        f"duration        {d['sim_time_s']:.1f} s of sim time, {d['steps']} steps; "
        f"{d['wall_time_s']:.1f} s of wall time"
    )
    p(f"outcome         {d['outcome']}")
    fs = d["final_state"]
    if fs:
        p(
            f"final state     step {fs['step']}, t {fs['t_s']:.1f} s, alt {fs['alt_m']:,.0f} m, "
            f"speed {fs['speed_mps']:,.0f} m/s, at {fs['lat_deg']:.4f}°, {fs['lon_deg']:.4f}°"
        )
    if d["resets"] or d["paused_states"]:
        p(f"session         {d['resets']} reset(s), {d['paused_states']} paused states")
    if d["recorder_stopped"]:
        p(f"recorder        stopped: {d['recorder_stopped']}")
    p(f"messages        {d['messages']}")
    for t, n in d["topics"].items():
        p(f"  {t:22s} {n:>8d}")
    for n in d["notes"]:
        p(f"note: {n}")


# -- export ----------------------------------------------------------------------------------
def rows(fl: Flight, topic: str) -> tuple[list[str], list[dict]]:
    """(columns, rows) of a topic: times, then the fields; nested values as JSON text."""
    if topic not in m.TOPICS:
        raise LogError(f"topic {topic!r}: expected one of {', '.join(m.TOPICS)}")
    cols = ["log_time_ns", "publish_time_ns"] + [f for f in m.TOPICS[topic].type.__struct_fields__]
    out = []
    for t, lt, pt, msg in fl.records:
        if t != topic:
            continue
        d = msgspec.to_builtins(msg)
        row = {"log_time_ns": lt, "publish_time_ns": pt}
        for k, v in d.items():
            row[k] = json.dumps(v) if isinstance(v, (list, dict)) else v
        out.append(row)
    return cols, out


def write_csv(path: str, cols: list[str], data: list[dict]) -> None:
    f = sys.stdout if path == "-" else open(path, "w", newline="")
    try:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(data)
    finally:
        if f is not sys.stdout:
            f.close()


def write_parquet(path: str, cols: list[str], data: list[dict]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(data, schema=None) if data else pa.table({c: [] for c in cols})
    pq.write_table(table.select([c for c in cols if c in table.column_names]), path)


# -- the command -----------------------------------------------------------------------------
def add_args(ap: argparse.ArgumentParser) -> None:
    sub = ap.add_subparsers(dest="log_cmd", required=True)
    i = sub.add_parser("info", help="topics, counts, duration, scenario, outcome")
    i.add_argument("file", help="flight log (.mcap)")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    e = sub.add_parser("export", help="one topic's messages as a table (CSV or Parquet)")
    e.add_argument("file", help="flight log (.mcap)")
    e.add_argument("--topic", required=True, help=f"one of {', '.join(m.TOPICS)}")
    g = e.add_mutually_exclusive_group(required=True)
    g.add_argument("--csv", metavar="OUT", help="write CSV here ('-': stdout)")
    g.add_argument("--parquet", metavar="OUT", help="write Parquet here")


def main(args: argparse.Namespace) -> int:
    try:
        if args.log_cmd == "export" and args.topic not in m.TOPICS:
            raise LogError(f"--topic {args.topic!r}: expected one of {', '.join(m.TOPICS)}")
        out_path = getattr(args, "csv", None) or getattr(args, "parquet", None)
        if out_path and out_path != "-":
            d = os.path.dirname(os.path.abspath(out_path))
            if not os.path.isdir(d):
                raise LogError(f"{out_path}: no directory {d}")
        fl = load(args.file)
    except LogError as e:
        print(f"reentry log: {e}", file=sys.stderr)
        return 2
    if args.log_cmd == "info":
        d = info(fl)
        if args.json:
            print(json.dumps(d))
        else:
            print_info(d)
        return 0
    cols, data = rows(fl, args.topic)
    for n in fl.notes():
        print(f"reentry log: note: {n}", file=sys.stderr)
    try:
        if args.csv:
            write_csv(args.csv, cols, data)
        else:
            write_parquet(args.parquet, cols, data)
    except OSError as e:
        print(f"reentry log: cannot write {out_path}: {e}", file=sys.stderr)
        return 1
    if out_path != "-":
        print(f"{len(data)} {args.topic} messages → {out_path}", file=sys.stderr)
    return 0
