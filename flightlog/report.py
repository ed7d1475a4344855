"""`reentry report`: the debrief of one or more flight logs, as one self-contained HTML file.

    reentry report FLIGHT.mcap [MORE.mcap ...] [--out report.html]

For each log: a header (scenario, pilots, date, versions with the physics hash, outcome,
and what a truncated log lost), then one score per flight between resets (score.py),
side by side with the other logs' flights; the pictures (report_figures.py) overlay
every flight: the ground track with the destination and footprints, the time series
against the limits, altitude against speed with the limit lines; and, per flight, α and σ flown / commanded / recommended with who
flew and the events. Images are inline (data: URIs): the file needs no network and no
other file. The scores are also in the page as JSON (`<script id="scores">`), the
dataclasses' fields in SI, for a program to read.
"""

from __future__ import annotations

import argparse
import dataclasses
import html
import json
import os
import sys
import time
from dataclasses import dataclass

from flightlog.logtool import Flight, LogError, load
from flightlog.report_figures import (
    Run,
    attitude,
    corridor,
    data_uri,
    event_rows,
    ground_track,
    time_series,
)
from flightlog.resim import recorded_scenario
from flightlog.score import NEAR_FRACTION, LimitScore, SegmentScore, score, segments
from flightlog.words import km_words, miss_words
from pilot_console.display import Limits
from simnode.sources import sources_digest


@dataclass(frozen=True)
class LogDebrief:
    """One log, read and scored."""

    path: str
    scenario: str
    vehicle: str
    planet: str
    session: str
    date_utc: str  # the session's sim time 0
    clock: str
    versions: dict
    outcome: str
    complete: bool
    notes: tuple  # what was lost or refused, in words
    pilots: tuple  # who held control or sent it, in order of appearance
    destination: tuple | None  # (lat_deg, lon_deg)
    limits: Limits
    model: object  # the scenario's physics model (None: the log's scenario does not load)
    runs: tuple  # Run per flight


def _limits(fl: Flight, notes: list) -> tuple[Limits, object]:
    """The limits the flights are scored against, and the scenario's model (None when
    the log's scenario does not load here: the limits are then the scenario message's)."""
    try:
        sc = recorded_scenario(fl)
        return Limits.of(sc), sc.model
    except LogError as e:
        info = fl.scenario
        if info is None:
            notes.append(f"{e}: the limits drawn are the defaults ({Limits().load_g:g} g)")
            return Limits(), None
        notes.append(f"{e}: the limits are the scenario message's")
        return Limits(load_g=info.load_limit_g, heat_wpm2=info.heat_limit_wpm2), None


def _pilots(fl: Flight) -> tuple:
    """Who held control (authority events) or flew (the states' controls), in order."""
    seen = []
    for topic, _, _, msg in fl.records:
        if topic == "sim/event" and msg.event == "authority" and msg.detail:
            seen.append(msg.detail)
        elif topic == "sim/state" and msg.control_pilot_id:
            seen.append(msg.control_pilot_id)
    return tuple(dict.fromkeys(seen))


def debrief(path: str, first_style: int = 0) -> LogDebrief:
    """Read and score one log; LogError if it cannot be used at all."""
    fl = load(path)
    notes = list(fl.notes())
    limits, model = _limits(fl, notes)
    segs = segments(fl)
    if not segs:
        raise LogError(f"{path}: no sim/state in the log: no flight to report")
    info = fl.scenario
    dest = None
    if info is not None and info.destination_lat_deg is not None:
        dest = (info.destination_lat_deg, info.destination_lon_deg)
    stem = os.path.splitext(os.path.basename(path))[0]
    runs = tuple(
        Run(
            stem if len(segs) == 1 else f"{stem} · flight {s.index}",
            s,
            score(s, limits, dest),
            limits,
            first_style + k,
        )
        for k, s in enumerate(segs)
    )
    meta = fl.metadata.get("scenario", {})
    epoch = info.epoch_ns if info is not None else int(meta.get("epoch_ns", 0) or 0)
    statuses = fl.of("sim/status")
    recorded = fl.metadata.get("versions", {}).get("physics")
    if recorded is not None and recorded != sources_digest():
        notes.append(
            f"recorded with other physics (sources {recorded}, these are {sources_digest()}): "
            "the limit lines of altitude against speed are this reentry's model"
        )
    if not fl.report.complete:
        last = runs[-1].score
        notes.insert(0, f"the report holds the log up to sim time {last.t_end_s:.1f} s")
    return LogDebrief(
        path=path,
        scenario=info.name if info is not None else meta.get("name", "?"),
        vehicle=info.vehicle if info is not None else meta.get("vehicle", "?"),
        planet=info.planet if info is not None else meta.get("planet", "?"),
        session=fl.session or "?",
        date_utc=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(epoch * 1e-9))
        if epoch
        else "?",
        clock=statuses[-1].clock if statuses else "?",
        versions=dict(fl.metadata.get("versions", {})),
        outcome=runs[-1].score.outcome + ("" if fl.report.complete else " (log truncated)"),
        complete=fl.report.complete,
        notes=tuple(notes),
        pilots=_pilots(fl),
        destination=dest,
        limits=limits,
        model=model,
        runs=runs,
    )


# -- the page --------------------------------------------------------------------------------
CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1150px; color: #111; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; } h3 { font-size: 1em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #eee; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.lost { border: 2px solid #b00020; padding: 0.5em 0.8em; background: #fff4f4; }
.over { color: #b00020; font-weight: bold; }
img { max-width: 100%; display: block; margin: 0.5em 0; border: 1px solid #ddd; }
"""


def _e(x) -> str:
    return html.escape(str(x))


def _limit_cell(s: LimitScore, unit_scale: float, unit: str, digits: int) -> str:
    text = f"{s.peak * unit_scale:,.{digits}f} {unit} at {s.t_peak_s:.0f} s"
    if s.limit:
        share = s.peak_share
        text += f" · {100 * share:.0f} % of {s.limit * unit_scale:,.{digits}f} {unit}"
        if share > 1.0:
            return f'<span class="over">{_e(text)}</span>'
    return _e(text)


def _near_cell(s: LimitScore) -> str:
    if not s.limit:
        return "no limit set"
    text = f"{s.near_s:.1f} s near · {s.over_s:.1f} s over"
    return f'<span class="over">{_e(text)}</span>' if s.over_s > 0 else _e(text)


def _miss_cell(s: SegmentScore) -> str:
    if s.miss_m is None:
        return "no destination"
    return _e(f"{km_words(s.miss_m)}: {miss_words(s.miss_along_m, s.miss_cross_m)}")


SCORE_ROWS = (
    ("outcome", lambda s: _e(s.outcome)),
    ("time of flight", lambda s: f"{s.time_of_flight_s:.1f} s"),
    ("miss (range to go at the end)", _miss_cell),
    ("peak load", lambda s: _limit_cell(s.load, 1.0, "g", 2)),
    (f"load: time near (≥ {NEAR_FRACTION:.0%}) / over the limit", lambda s: _near_cell(s.load)),
    ("peak heat rate", lambda s: _limit_cell(s.heat_rate, 1e-4, "W/cm²", 0)),
    ("heat rate: time near / over", lambda s: _near_cell(s.heat_rate)),
    ("peak rad-eq temperature", lambda s: _limit_cell(s.temperature, 1.0, "K", 0)),
    ("temperature: time near / over", lambda s: _near_cell(s.temperature)),
    ("peak heat-sink temperature", lambda s: f"{s.peak_heatsink_temp_k:,.0f} K"),
    ("heat load", lambda s: f"{s.heat_load_jpm2 / 1e7:.2f} kJ/cm²"),
    ("bank reversals", lambda s: str(s.bank_reversals)),
    (
        "first dip",
        lambda s: "none" if s.first_dip_alt_m is None else f"{s.first_dip_alt_m / 1e3:.1f} km",
    ),
    ("range flown", lambda s: km_words(s.range_m)),
    (
        "end: altitude, speed",
        lambda s: f"{s.final_alt_m / 1e3:,.1f} km, {s.final_speed_mps:,.0f} m/s",
    ),
    (
        "flown by",
        lambda s: _e(", ".join(f"{p or '(none)'} {t:.0f} s" for p, t in s.flown_by_s.items())),
    ),
    ("paused states", lambda s: str(s.paused_states)),
)


def scores_table(runs: list[Run]) -> str:
    """Quantities down, flights across."""
    head = "".join(f"<th>{_e(r.label)}</th>" for r in runs)
    rows = [f"<tr><th>flight</th>{head}</tr>"]
    for name, cell in SCORE_ROWS:
        tds = "".join(f'<td class="num">{cell(r.score)}</td>' for r in runs)
        rows.append(f"<tr><th>{_e(name)}</th>{tds}</tr>")
    return "<table class='scores'>" + "".join(rows) + "</table>"


def _header(d: LogDebrief) -> str:
    v = d.versions
    rows = [
        ("file", d.path),
        ("scenario", f"{d.scenario}: {d.vehicle} at {d.planet}"),
        ("pilots", ", ".join(d.pilots) or "none recorded"),
        ("date", d.date_utc),
        ("session, clock", f"{d.session}, {d.clock}"),
        ("versions", f"reentry {v.get('reentry', '?')}, physics {v.get('physics', '?')}"),
        ("outcome", f"{d.outcome} ({len(d.runs)} flight{'s' * (len(d.runs) > 1)})"),
    ]
    out = (
        "<table class='header'>"
        + "".join(f"<tr><th>{_e(a)}</th><td>{_e(b)}</td></tr>" for a, b in rows)
        + "</table>"
    )
    if d.notes:
        kind = "This log is incomplete" if not d.complete else "Notes on this log"
        out += (
            f"<div class='lost'><b>{kind}:</b><ul>"
            + "".join(f"<li>{_e(n)}</li>" for n in d.notes)
            + "</ul></div>"
        )
    return out


def _img(fig, alt: str) -> str:
    return f'<img alt="{_e(alt)}" src="{data_uri(fig)}">'


def _flight_section(r: Run) -> str:
    rows = event_rows(r.segment)
    table = (
        "<table class='events'><tr><th>#</th><th>sim time</th><th>event</th></tr>"
        + "".join(
            f"<tr><td class='num'>{n}</td><td class='num'>{t:.1f} s</td><td>{_e(w)}</td></tr>"
            for n, t, w in rows
        )
        + "</table>"
    )
    fig = attitude(r, f"{r.label}: α and σ flown, commanded and recommended; who flew; events")
    return f"<h3>{_e(r.label)}</h3>" + _img(fig, f"attitude of {r.label}") + table


def _scores_json(debriefs: list[LogDebrief]) -> str:
    """The scores for a program: the dataclasses' fields, per flight, in a script
    element (a "</" inside would end it early: written "<\\/", the same JSON)."""
    rows = [
        {"label": r.label, "file": d.path, **dataclasses.asdict(r.score)}
        for d in debriefs
        for r in d.runs
    ]
    text = json.dumps(rows).replace("</", "<\\/")
    return f'<script type="application/json" id="scores">{text}</script>'


def page(debriefs: list[LogDebrief], progress=None) -> str:
    """The report's HTML."""
    say = progress or (lambda s: None)
    runs = [r for d in debriefs for r in d.runs]
    first = debriefs[0]
    title = first.scenario if len({d.scenario for d in debriefs}) == 1 else "several scenarios"
    made = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    parts = [
        f"<h1>Flight report: {_e(title)}</h1>",
        f"<p>{len(debriefs)} log(s), {len(runs)} flight(s); made {made} by reentry report.</p>",
    ]
    for d in debriefs:
        parts.append(f"<h2>{_e(os.path.basename(d.path))}</h2>" + _header(d))
    parts.append("<h2>Scores</h2>" + scores_table(runs))
    say("drawing the ground track")
    track = ground_track(runs, first.destination, first.limits.radius_m, "Ground track")
    parts.append("<h2>Ground track</h2>" + _img(track, "ground track"))
    say("drawing the time series")
    series = time_series(runs, "The flights against sim time, with the limits")
    parts.append("<h2>Against the limits</h2>" + _img(series, "time series"))
    say("drawing the corridor")
    alt_speed = corridor(runs, first.model, "Altitude against speed, with the limits")
    parts.append(_img(alt_speed, "altitude against speed"))
    parts.append("<h2>Attitude, who flew, events</h2>")
    for r in runs:
        say(f"drawing the attitude of {r.label}")
        parts.append(_flight_section(r))
    parts.append(_scores_json(debriefs))
    head = f"<meta charset='utf-8'><title>Flight report: {_e(title)}</title><style>{CSS}</style>"
    return (
        f"<!DOCTYPE html><html lang='en'><head>{head}</head><body>{''.join(parts)}</body></html>\n"
    )


# -- the command -----------------------------------------------------------------------------
def default_out(first: str) -> str:
    return os.path.splitext(first)[0] + ".html"


def add_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("files", nargs="+", metavar="FLIGHT.mcap", help="flight logs (one or more)")
    ap.add_argument("--out", help="the HTML file to write (default: the first log's name, .html)")


def main(args: argparse.Namespace) -> int:
    out = args.out or default_out(args.files[0])
    d = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(d):
        print(f"reentry report: --out {out}: no directory {d}", file=sys.stderr)
        return 2
    if os.path.isdir(out):
        print(
            f"reentry report: --out {out}: a directory (give the HTML file's name)", file=sys.stderr
        )
        return 2
    say = lambda s: print(f"reentry report: {s}", file=sys.stderr, flush=True)
    debriefs = []
    try:
        for f in args.files:
            debriefs.append(debrief(f, sum(len(x.runs) for x in debriefs)))
            # said once read: a log that cannot be used gets its one line, nothing before
            n = len(debriefs[-1].runs)
            say(f"read {f}: {n} flight{'s' if n != 1 else ''}")
    except LogError as e:
        print(f"reentry report: {e}", file=sys.stderr)
        return 2
    text = page(debriefs, say)
    try:
        with open(out, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as e:
        print(f"reentry report: cannot write {out}: {e}", file=sys.stderr)
        return 1
    print(out)
    return 0
