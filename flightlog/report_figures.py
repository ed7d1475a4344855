"""The flight report's pictures, as matplotlib Figures (no pyplot: no backend, no
display): the ground track, the time series against the limits, altitude against
speed with the limit lines, and the attitude flown against commanded against
recommended with who flew and the events.

Every flight drawn is a `Run` (one segment of one log). Runs overlaid are told apart
by line style as well as colour (STYLES: the Okabe–Ito palette, which also survives
grey printing by its dashes); within the attitude picture, flown / commanded /
recommended are solid / dashed / dotted. Limit lines are drawn in LIMIT_COLOR with
their value in words beside them.
"""

from __future__ import annotations

import base64
import io
from dataclasses import dataclass

import numpy as np

from flightlog.charts import TrackOrigin
from flightlog.limits import limit_lines
from flightlog.score import NEAR_FRACTION, Segment, SegmentScore
from flightlog.words import event_words
from pilot_console.display import Limits

# (colour, line style): Okabe–Ito, each with its own dash
STYLES = (
    ("#0072B2", "-"),
    ("#D55E00", "--"),
    ("#009E73", "-."),
    ("#CC79A7", ":"),
    ("#E69F00", (0, (5, 1, 1, 1, 1, 1))),
    ("#56B4E9", (0, (8, 2))),
    ("#000000", (0, (1, 1))),
)
LIMIT_COLOR = "#B00020"
FOOTPRINT_STYLES = ("0.35", "0.55", "0.75")  # the footprints' greys, earliest darkest
# events marked on the attitude picture's time axis (the joins of nodes are not)
MARKED_EVENTS = frozenset(
    {
        "pause",
        "resume",
        "reset",
        "jettison",
        "match_point",
        "load_limit_start",
        "load_limit_end",
        "heat_limit_start",
        "heat_limit_end",
        "authority",
        "pilot_lost",
        "first_dip",
        "skip_out",
        "end_of_entry",
        "ground_impact",
        "timeout",
        "aborted",
    }
)
FOOTPRINTS_SHOWN = 3
CLOSE_UP_MIN_KM, CLOSE_UP_MAX_KM = 2.0, 200.0  # the destination's close-up: half its width


@dataclass(frozen=True)
class Run:
    """One flight as drawn: its label in legends and its figures."""

    label: str
    segment: Segment
    score: SegmentScore
    limits: Limits
    style: int  # index into STYLES


def _style(run: Run) -> dict:
    c, ls = STYLES[run.style % len(STYLES)]
    return {"color": c, "ls": ls}


def _t_s(states) -> np.ndarray:
    return np.array([s.t_ns for s in states], dtype=float) * 1e-9


def data_uri(fig, dpi: int = 100) -> str:
    """The figure as a PNG data: URI (for an <img> of a self-contained page)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def marked_events(seg: Segment) -> list:
    """The events of a flight that its attitude picture marks, numbered in order."""
    return [e for e in seg.events if e.event in MARKED_EVENTS]


# -- ground track ----------------------------------------------------------------------------
def _footprints(seg: Segment, n: int = FOOTPRINTS_SHOWN) -> list:
    """Up to n footprints with an outline, spread over the flight."""
    have = [f for f in seg.footprints if len(f.boundary) >= 3]
    if len(have) <= n:
        return have
    return [have[round(i)] for i in np.linspace(0, len(have) - 1, n)]


def ground_track(runs: list[Run], destination, radius_m: float, title: str):
    """Downrange against crossrange (km, left of the entry's track up) from the first
    run's first state; the destination, and the longest run's footprints at a few
    moments with where the vehicle was then. With a destination, a close-up of it
    beside: where each flight ended against it, at one scale for both axes."""
    from matplotlib.figure import Figure

    first = runs[0].segment.states[0]
    origin = TrackOrigin(first.lat_deg, first.lon_deg, first.heading_deg, radius_m)
    longest = max(runs, key=lambda r: len(r.segment.states))
    fig = Figure(figsize=(12.0, 5.2), layout="constrained")
    if destination is None:
        ax, close = fig.subplots(), None
    else:
        ax, close = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2.3, 1]})
    for i, f in enumerate(_footprints(longest.segment)):
        lat, lon = zip(*f.boundary)
        xy = origin.km(lat, lon)
        x, y = np.append(xy[:, 0], xy[0, 0]), -np.append(xy[:, 1], xy[0, 1])
        grey = FOOTPRINT_STYLES[i % len(FOOTPRINT_STYLES)]
        ax.fill(x, y, color=grey, alpha=0.18, lw=0)
        ax.plot(x, y, color=grey, lw=1.0, label=f"reachable from t = {f.t_ns * 1e-9:.0f} s")
        at = next((s for s in longest.segment.states if s.step >= f.step), None)
        if at is not None:
            p = origin.km(at.lat_deg, at.lon_deg)[0]
            ax.plot(p[0], -p[1], "o", color=grey, ms=6, mec="black", mew=0.6)
    ends = []
    for r in runs:
        st = r.segment.states
        xy = origin.km([s.lat_deg for s in st], [s.lon_deg for s in st])
        for a in (ax, close) if close is not None else (ax,):
            a.plot(xy[:, 0], -xy[:, 1], lw=1.8, label=r.label if a is ax else None, **_style(r))
            a.plot(xy[-1, 0], -xy[-1, 1], "s", color=_style(r)["color"], ms=6, mec="black")
        ends.append(xy[-1])
    ax.set_title(title + " (squares: where each flight ended; dots: the vehicle at each footprint)")
    if close is not None:
        d = origin.km(*destination)[0]
        for a in (ax, close):
            a.plot(
                d[0],
                -d[1],
                "X",
                color="black",
                ms=11,
                zorder=5,
                label=None if a is close else "destination",
            )
        _close_up(close, d, np.array(ends))
    _track_frame(ax)
    ax.set_xlabel("downrange along the entry's ground track (km)")
    ax.set_ylabel("crossrange (km, left of the track +)")
    ax.grid(True, lw=0.3, color="0.85")
    fig.legend(loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    return fig


def _close_up(ax, dest_km, ends_km) -> None:
    """The destination's surroundings: the flights' ends within the frame (at least
    ±CLOSE_UP_MIN_KM, at most ±CLOSE_UP_MAX_KM: a flight beyond is off the frame)."""
    far = float(np.max(np.abs(ends_km - dest_km))) if len(ends_km) else 0.0
    half = min(max(1.3 * far, CLOSE_UP_MIN_KM), CLOSE_UP_MAX_KM)
    ax.set_xlim(dest_km[0] - half, dest_km[0] + half)
    ax.set_ylim(-dest_km[1] - half, -dest_km[1] + half)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, lw=0.3, color="0.85")
    ax.set_xlabel("downrange (km)")
    ax.set_ylabel("crossrange (km, left +)")
    ax.set_title(f"close-up of the destination (±{half:,.1f} km)", fontsize=9)
    beyond = int(np.sum(np.max(np.abs(ends_km - dest_km), axis=1) > half)) if len(ends_km) else 0
    if beyond:
        ax.text(
            0.5,
            0.04,
            f"{beyond} flight{'s' * (beyond > 1)} ended beyond this frame",
            transform=ax.transAxes,
            ha="center",
            fontsize=8,
        )


def _track_frame(ax) -> None:
    """At least ±5 % of the downrange span across, so that a straight track is not a
    hairline at the top of a frame of a few km."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    half = max(0.5 * (y1 - y0), 0.05 * (x1 - x0))
    mid = 0.5 * (y0 + y1)
    ax.set_ylim(mid - half, mid + half)


# -- time series -----------------------------------------------------------------------------
# (state field, scale to the plotted unit, axis label, limit attribute of Limits)
SERIES = (
    ("alt_m", 1e-3, "altitude (km)", None),
    ("speed_mps", 1e-3, "speed (km/s)", None),
    ("fpa_deg", 1.0, "flight-path angle γ (°)", None),
    ("load_g", 1.0, "load factor (g)", "load_g"),
    ("heat_rate_wpm2", 1e-4, "stagnation heat rate (W/cm²)", "heat_wpm2"),
    ("rad_eq_temp_k", 1.0, "radiation-equilibrium temperature (K)", "temp_k"),
)
LIMIT_WORDS = {
    "load_g": lambda v: f"load limit {v:g} g",
    "heat_wpm2": lambda v: f"heat-rate limit {v / 1e4:g} W/cm²",
    "temp_k": lambda v: f"{v:,.0f} K: rad-eq at the heat-rate limit",
}


def time_series(runs: list[Run], title: str):
    """Altitude, speed, γ, load, heat rate and temperature against sim time, every run
    overlaid, each limit a labelled line (and its 90 % a faint one)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 9.0), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True).ravel()
    for ax, (name, scale, label, limit_attr) in zip(axes, SERIES):
        for r in runs:
            st = r.segment.states
            ax.plot(_t_s(st), [getattr(s, name) * scale for s in st], lw=1.8, **_style(r))
        if limit_attr is not None:
            _limit_lines(ax, runs, limit_attr, scale)
        ax.set_ylabel(label)
        ax.set_title(label.split(" (")[0], fontsize=9)
        ax.grid(True, lw=0.3, color="0.85")
    for ax in axes[-2:]:
        ax.set_xlabel("sim time (s)")
    handles = [axes[0].lines[i] for i in range(len(runs))]
    fig.legend(handles, [r.label for r in runs], loc="outside lower center", ncols=4, frameon=False)
    fig.suptitle(title, fontsize=11)
    return fig


def _limit_lines(ax, runs: list[Run], attr: str, scale: float) -> None:
    values = sorted({getattr(r.limits, attr) for r in runs} - {None})
    for v in values:
        ax.axhline(v * scale, color=LIMIT_COLOR, lw=1.2, ls="--")
        ax.axhline(NEAR_FRACTION * v * scale, color=LIMIT_COLOR, lw=0.6, ls=":", alpha=0.7)
        ax.annotate(
            LIMIT_WORDS[attr](v),
            (1.0, v * scale),
            xycoords=("axes fraction", "data"),
            xytext=(-4, 3),
            textcoords="offset points",
            ha="right",
            va="bottom",
            fontsize=8,
            color=LIMIT_COLOR,
        )
    if values:
        lo, hi = ax.get_ylim()
        top = max(hi, 1.12 * max(values) * scale)
        ax.set_ylim(lo, top)
        # over the (lowest) limit: the zone a flight should stay out of
        ax.axhspan(values[0] * scale, top, color=LIMIT_COLOR, alpha=0.08, lw=0)


# -- corridor -------------------------------------------------------------------------------
def corridor(runs: list[Run], model, title: str):
    """Altitude against speed, every run overlaid, with the model's load (and heat-rate)
    limit lines at the first run's typical α (flightlog.limits: the sim's own forces
    and heating in still air; below a line the vehicle is over that limit); the peak
    load of each run marked. model None (a log without a loadable scenario): no lines."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 5.6), layout="constrained")
    ax = fig.subplots()
    v_max = max(s.speed_mps for r in runs for s in r.segment.states)
    h_max = max(s.alt_m for r in runs for s in r.segment.states)
    for r in runs:
        st = r.segment.states
        ax.plot(
            [s.speed_mps / 1e3 for s in st],
            [s.alt_m / 1e3 for s in st],
            lw=1.8,
            label=r.label,
            **_style(r),
        )
        k = max(range(len(st)), key=lambda i: st[i].load_g)
        ax.plot(
            st[k].speed_mps / 1e3,
            st[k].alt_m / 1e3,
            "v",
            color=_style(r)["color"],
            mec="black",
            ms=7,
        )
    if model is not None:
        first = runs[0].segment.states
        alpha = float(np.median([s.alpha_deg for s in first]))
        attached = first[0].drag_body_attached
        for line, ls in zip(limit_lines(model, alpha, attached, 1.05 * v_max), ("--", "-.")):
            unit = f"{line.limit:g} g" if line.what == "load" else f"{line.limit / 1e4:g} W/cm²"
            ax.plot(
                line.speed_mps / 1e3,
                line.alt_m / 1e3,
                color=LIMIT_COLOR,
                lw=1.3,
                ls=ls,
                label=f"{line.what} limit {unit} at α {alpha:.0f}° (over it below the line)",
            )
            # the zone over the limit, as on the time series
            ok = np.isfinite(line.alt_m)
            ax.fill_between(
                line.speed_mps[ok] / 1e3,
                0.0,
                line.alt_m[ok] / 1e3,
                color=LIMIT_COLOR,
                alpha=0.07,
                lw=0,
            )
    ax.set_xlim(0.0, 1.05 * v_max / 1e3)
    ax.set_ylim(0.0, 1.05 * h_max / 1e3)
    ax.set_xlabel("speed (km/s)")
    ax.set_ylabel("altitude (km)")
    ax.set_title(title + " (triangles: each flight's peak load)", fontsize=10)
    ax.grid(True, lw=0.3, color="0.85")
    ax.legend(loc="upper left", fontsize=8)
    return fig


# -- attitude --------------------------------------------------------------------------------
def attitude(run: Run, title: str):
    """α and σ flown (solid), commanded (dashed) and recommended by guidance (dotted,
    held until its next command); beneath, who flew (the pilot whose control was in
    effect) and the events, numbered as in the report's table."""
    from matplotlib.figure import Figure

    seg = run.segment
    st = seg.states
    t = _t_s(st)
    fig = Figure(figsize=(11.0, 6.8), layout="constrained")
    a_ax, b_ax, who_ax = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [3, 3, 1.3]})
    g = seg.guidance
    tg = np.array([c.t_ns for c in g], dtype=float) * 1e-9
    for ax, flown, cmd, rec, label in (
        (a_ax, "alpha_deg", "alpha_cmd_deg", "alpha_deg", "angle of attack α (°)"),
        (b_ax, "bank_deg", "bank_cmd_deg", "bank_deg", "bank angle σ (°)"),
    ):
        ax.plot(t, [getattr(s, flown) for s in st], color="black", lw=1.6, label="flown")
        ax.plot(
            t, [getattr(s, cmd) for s in st], color="#0072B2", lw=1.3, ls="--", label="commanded"
        )
        if len(g):
            ax.step(
                tg,
                [getattr(c, rec) for c in g],
                where="post",
                color="#D55E00",
                lw=1.6,
                ls=":",
                label="recommended (guidance)",
            )
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3, color="0.85")
        ax.legend(loc="upper right", fontsize=8, ncols=3)
    _who_flew(who_ax, st, t)
    for n, e in enumerate(marked_events(seg), 1):
        te = e.t_ns * 1e-9
        for ax in (a_ax, b_ax, who_ax):
            ax.axvline(te, color="0.4", lw=0.7, ls=(0, (2, 2)))
        who_ax.annotate(
            str(n),
            (te, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 2),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=7,
        )
    who_ax.set_xlabel("sim time (s)   ·   numbered lines: the events in the table below")
    a_ax.set_title(title, fontsize=10)
    return fig


HATCHES = ("", "//", "xx", "..", "\\\\", "++")


def flown_spans(states, t) -> dict[str, list[tuple[float, float]]]:
    """Pilot id → (start s, length s) of the stretches flown under its controls (the
    interval to a state is flown under the control that state names)."""
    out: dict[str, list[tuple[float, float]]] = {}
    start = who = None
    for i in range(1, len(states)):
        pid = states[i].control_pilot_id or "(no control yet)"
        if pid != who:
            if who is not None:
                out.setdefault(who, []).append((start, float(t[i - 1]) - start))
            start, who = float(t[i - 1]), pid
    if who is not None:
        out.setdefault(who, []).append((start, float(t[-1]) - start))
    return out


def _who_flew(ax, states, t) -> None:
    """A band per pilot over the stretches flown under its controls."""
    spans = flown_spans(states, t)
    for k, (pid, sp) in enumerate(spans.items()):
        c, _ = STYLES[k % len(STYLES)]
        ax.broken_barh(
            sp,
            (k + 0.15, 0.7),
            facecolors=c,
            edgecolor="black",
            lw=0.6,
            hatch=HATCHES[k % len(HATCHES)],
            alpha=0.85,
        )
    ax.set_yticks([k + 0.5 for k in range(len(spans))], list(spans), fontsize=8)
    ax.set_ylim(0, max(1, len(spans)))
    ax.set_ylabel("who flew", fontsize=8)


def event_rows(seg: Segment) -> list[tuple[int, float, str]]:
    """(number, sim time s, words) of the marked events of a flight."""
    return [(n, e.t_ns * 1e-9, event_words(e)) for n, e in enumerate(marked_events(seg), 1)]
