"""What the console shows, as pure functions of the messages (no textual, no bus).

- `footprint_cells`: the lecture's Fig. 22 in character cells: the reachable
  area (boundary), the constant-α and constant-σ lines of the trim grid, the
  destination (X), where the current trim lands (+), where the recommended
  trim lands (o; @ when it is on the destination's cell, * for the current). The map is in downrange / crossrange from the vehicle's
  ground track (great-circle along- and cross-track distances), downrange to
  the right and left of track up, each axis scaled to fill the box (the area
  is long and narrow: equal scales would make it a sliver), the extents given
  in the caption.
- `instrument_lines`: altitude, speed (m/s and mph), γ, load bar with the
  limit, heat rate, temperature, heat load, range to go, the miss of the trim
  flown and of the recommended one (`miss_lines`), α / σ, phase, clock.
- `warnings`: limit approaching or exceeded, skip-out risk, destination out
  of the footprint, off the recommendation for STRAY_S (`StrayWatch`),
  guidance lost, sim silent, who has control.

Lines are lists of (text, style) segments; styles are names the app maps to
colours (`STYLES`), so the logic is tested on plain text.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from contract import messages as M
from simnode.physics.constants import FT_M, MILE_M

MPH_MPS = MILE_M / 3600.0
SIGMA_SB = 5.670374419e-8
STYLES = {
    "": "",
    "alpha": "cyan",
    "bank": "yellow",
    "boundary": "bold white",
    "over": "red",
    "dest": "bold red",
    "pred": "bold green",
    "rec": "bold magenta",
    "label": "dim",
    "ok": "green",
    "caution": "bold yellow",
    "alert": "bold white on red",
    "info": "bold cyan",
    "value": "bold",
    "dim": "dim",
}


# The miss line's colours: on target within MISS_OK_M (guidance's own tolerance is
# 100 m; a km is what a pilot reads as "there"), a caution up to MISS_CAUTION_M.
MISS_ON_M = 50.0  # a miss component under this is not worth a word
MISS_OK_M = 1_000.0
MISS_CAUTION_M = 20_000.0
# A caution when the attitude flown strays from guidance's recommendation by more than
# STRAY_BANK_DEG in σ or STRAY_ALPHA_DEG in α for STRAY_S of sim time or longer
STRAY_BANK_DEG = 10.0
STRAY_ALPHA_DEG = 5.0
STRAY_S = 5.0
# ... counting only while the error is not closing at this rate or faster: a reversal
# being flown (σ swung at the vehicle's rate limit, 20°/s on the presets) is not a stray
STRAY_CLOSING_DPS = 2.0


@dataclass(frozen=True)
class Limits:
    """What the instruments measure against, from the scenario."""

    load_g: float = 10.0
    heat_wpm2: float | None = None
    temp_k: float | None = None  # radiation-equilibrium temperature at the heat limit
    radius_m: float = 6.371e6
    mu_m3ps2: float = 3.986004418e14
    alpha_range_deg: tuple[float, float] = (0.0, 90.0)
    bank_max_deg: float = 180.0
    drag_body: bool = False  # the vehicle tows a drag body it can jettison (UTIA)

    @classmethod
    def of(cls, scenario) -> "Limits":
        m = scenario.model
        heat = m.heat_limit_wpm2 or None
        eps = getattr(m.vehicle, "emissivity", None) or 0.8
        temp = (heat / (eps * SIGMA_SB)) ** 0.25 if heat else None
        v = m.vehicle
        return cls(
            m.load_limit_g,
            heat,
            temp,
            m.planet.radius_m,
            m.planet.mu_m3ps2,
            (v.alpha_min_deg, v.alpha_max_deg),
            v.bank_max_deg,
            v.drag_body is not None,
        )


# ---------------------------------------------------------------- the footprint map


def track_frame(lat_deg: float, lon_deg: float, heading_deg: float, radius_m: float):
    """A function (lat, lon) → (downrange_km, crossrange_km, left of track positive)
    along the great circle through the vehicle along its heading."""
    la, lo, h = map(math.radians, (lat_deg, lon_deg, heading_deg))
    p = (math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la))
    north = (-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la))
    east = (-math.sin(lo), math.cos(lo), 0.0)
    d = tuple(math.cos(h) * n + math.sin(h) * e for n, e in zip(north, east))
    # p × d: the normal of the track's great circle, pointing left of track
    n = (p[1] * d[2] - p[2] * d[1], p[2] * d[0] - p[0] * d[2], p[0] * d[1] - p[1] * d[0])
    km = radius_m / 1000.0

    def to_track(lat: float, lon: float) -> tuple[float, float]:
        a, b = math.radians(lat), math.radians(lon)
        q = (math.cos(a) * math.cos(b), math.cos(a) * math.sin(b), math.sin(a))
        dot = lambda u, v: u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
        cross = math.asin(max(-1.0, min(1.0, dot(q, n))))
        along = math.atan2(dot(q, d), dot(q, p))
        return along * km, cross * km

    return to_track


class CellMap:
    """A width × height grid of (char, style); later marks win where they rank higher."""

    RANK = {
        "": 0,
        "label": 1,
        "bank": 2,
        "alpha": 3,
        "over": 3,
        "boundary": 4,
        "rec": 5,
        "pred": 6,
        "dest": 7,
    }

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.cells = [[(" ", "")] * width for _ in range(height)]

    def put(self, col: int, row: int, ch: str, style: str) -> None:
        if 0 <= col < self.width and 0 <= row < self.height:
            if self.RANK.get(style, 1) >= self.RANK.get(self.cells[row][col][1], 0):
                self.cells[row][col] = (ch, style)

    def mark(self, col: int, row: int, ch: str, style: str) -> None:
        """A marker that replaces whatever the cell holds."""
        if 0 <= col < self.width and 0 <= row < self.height:
            self.cells[row][col] = (ch, style)

    def text(self, col: int, row: int, s: str, style: str = "label") -> bool:
        """Write a label if every cell it needs is blank (labels never hide lines)."""
        if row < 0 or row >= self.height or col < 0 or col + len(s) > self.width:
            return False
        if any(self.cells[row][c][0] != " " for c in range(col, col + len(s))):
            return False
        for i, ch in enumerate(s):
            self.cells[row][col + i] = (ch, style)
        return True

    def line(self, c0: int, r0: int, c1: int, r1: int, style: str, ch: str = "") -> None:
        """A straight run of cells, in `ch` or a character that follows the slope
        (rows grow downward)."""
        dc, dr = c1 - c0, r1 - r0
        if ch:
            pass
        elif abs(dr) * 2.5 <= abs(dc):
            ch = "-"
        elif abs(dc) * 2.5 <= abs(dr):
            ch = "|"
        else:
            ch = "/" if (dc > 0) == (dr < 0) else "\\"
        n = max(abs(dc), abs(dr), 1)
        for i in range(n + 1):
            self.put(round(c0 + dc * i / n), round(r0 + dr * i / n), ch, style)

    def rows(self) -> list[list[tuple[str, str]]]:
        """Each row as runs of (text, style)."""
        out = []
        for row in self.cells:
            runs: list[tuple[str, str]] = []
            for ch, st in row:
                if runs and runs[-1][1] == st:
                    runs[-1] = (runs[-1][0] + ch, st)
                else:
                    runs.append((ch, st))
            out.append(runs)
        return out

    def plain(self) -> list[str]:
        return ["".join(ch for ch, _ in row) for row in self.cells]


@dataclass
class MapView:
    cells: CellMap
    caption: str  # the extents, e.g. "downrange 1,200-3,400 km ..."


def _fmt_km(v: float) -> str:
    return f"{v:,.0f}"


def _label(cm: CellMap, c: int, r: int, label: str) -> None:
    """A line's label beside its end: right, left, above, below, where it is blank."""
    n = len(label)
    for cc, rr in ((c + 1, r), (c - n, r), (c - n // 2, r - 1), (c - n // 2, r + 1)):
        if cm.text(cc, rr, label):
            return


def footprint_cells(
    fp, state, width: int, height: int, radius_m: float = 6.371e6, recommended=None
) -> MapView:
    """The footprint message `fp` (GuidanceFootprint) seen from `state` (SimState;
    None: from the footprint's own current landing point). `recommended`: the
    guidance/command, whose predicted landing point is marked 'o'."""
    cm = CellMap(max(width, 1), max(height, 1))
    if fp is None:
        msg = "waiting for guidance/footprint"
        cm.text(max(0, (width - len(msg)) // 2), height // 2, msg[:width], "dim")
        return MapView(cm, "")
    if state is not None:
        to = track_frame(state.lat_deg, state.lon_deg, state.heading_deg, radius_m)
    else:
        to = track_frame(fp.current_lat_deg, fp.current_lon_deg, 0.0, radius_m)
    na, nb = len(fp.alphas_deg), len(fp.banks_deg)
    pts: list[tuple[float, float] | None] = []
    for i, (la, lo) in enumerate(zip(fp.landing_lat_deg, fp.landing_lon_deg)):
        bad = fp.flags[i] & (M.FLAG_SKIP | M.FLAG_NO_LANDING) if i < len(fp.flags) else 0
        ok = not bad and math.isfinite(la) and math.isfinite(lo)
        pts.append(to(la, lo) if ok else None)
    boundary = [to(la, lo) for la, lo in fp.boundary]
    dest = (
        to(fp.destination_lat_deg, fp.destination_lon_deg)
        if fp.destination_lat_deg is not None and fp.destination_lon_deg is not None
        else None
    )
    pred = to(fp.current_lat_deg, fp.current_lon_deg)
    rec = (
        to(recommended.predicted_lat_deg, recommended.predicted_lon_deg)
        if recommended is not None
        else None
    )
    every = [p for p in pts if p] + boundary + [p for p in (dest, pred) if p]
    if not every:
        cm.text(0, height // 2, "footprint: no landing trims"[:width], "dim")
        return MapView(cm, "")
    xs, ys = [p[0] for p in every], [p[1] for p in every]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    # a margin of a cell or two, and never a zero extent
    padx = max((x1 - x0) * 0.04, 1.0)
    pady = max((y1 - y0) * 0.08, 1.0)
    x0, x1, y0, y1 = x0 - padx, x1 + padx, y0 - pady, y1 + pady
    W, H = cm.width, cm.height

    def cell(p):
        return (round((p[0] - x0) / (x1 - x0) * (W - 1)), round((y1 - p[1]) / (y1 - y0) * (H - 1)))

    def over(i):
        return i < len(fp.flags) and fp.flags[i] & M.FLAG_OVER

    # constant-α lines: rows of the α-major grid; constant-σ lines: its columns
    for ia in range(na):
        for ib in range(nb - 1):
            i, j = ia * nb + ib, ia * nb + ib + 1
            if pts[i] and pts[j]:
                cm.line(*cell(pts[i]), *cell(pts[j]), "over" if over(i) or over(j) else "alpha")
    for ib in range(nb):
        for ia in range(na - 1):
            i, j = ia * nb + ib, (ia + 1) * nb + ib
            if pts[i] and pts[j]:
                cm.line(*cell(pts[i]), *cell(pts[j]), "over" if over(i) or over(j) else "bank", "·")
    # a bank-only footprint (one α, σ from -bank_max to +bank_max): its rungs of constant
    # |σ|, between the two signs' landings, where the reversals land
    mid = nb // 2
    rungs = [(mid - k, mid + k) for k in range(1, mid + 1)] if na == 1 else []
    for i, j in rungs:
        if pts[i] and pts[j]:
            cm.line(*cell(pts[i]), *cell(pts[j]), "over" if over(i) or over(j) else "bank", "·")
    for a, b in zip(boundary, boundary[1:] + boundary[:1]):
        c0, c1 = cell(a), cell(b)
        n = max(abs(c1[0] - c0[0]), abs(c1[1] - c0[1]), 1)
        for k in range(n + 1):
            cm.put(
                round(c0[0] + (c1[0] - c0[0]) * k / n),
                round(c0[1] + (c1[1] - c0[1]) * k / n),
                "#",
                "boundary",
            )
    # labels at the line ends, where there is room: α at the high-σ end, σ at the low-α end
    for ia in range(na):
        ends = [pts[ia * nb + ib] for ib in range(nb) if pts[ia * nb + ib]]
        if ends:
            _label(cm, *cell(ends[-1]), f"a{fp.alphas_deg[ia]:.0f}")
    for ib in range(nb) if na > 1 else ():
        ends = [pts[ia * nb + ib] for ia in range(na) if pts[ia * nb + ib]]
        if ends:
            _label(cm, *cell(ends[0]), f"s{fp.banks_deg[ib]:.0f}")
    for i, j in rungs:
        if pts[i] and pts[j]:
            _label(cm, *cell(pts[j]), f"±{abs(fp.banks_deg[j]):.0f}")
    on = _markers(cm, *(None if p is None else cell(p) for p in (rec, pred, dest)))
    # two lines of at most ~44 characters (the map's width in an 80-column terminal); the
    # markers + and o are named in the miss lines of the instruments
    caption = (
        f"downrange → {_fmt_km(x0 + padx)}…{_fmt_km(x1 - padx)} km  X dest{on}\n"
        f"across ↑ {_side_km(y1 - pady)} … {_side_km(y0 + pady)}"
    )
    return MapView(cm, caption)


def _markers(cm: CellMap, rec, pred, dest) -> str:
    """The recommended landing `o`, the current one `+` and the destination `X` at their
    cells (None: not drawn); a marker on the destination's cell stays in sight, `@` or
    `*` (the pilot's "on target"). Returns what the caption says of it."""
    if rec is not None:
        cm.put(*rec, "o", "rec")
    cm.put(*pred, "+", "pred")
    if dest is None:
        return ""
    cm.put(*dest, "X", "dest")
    if rec == dest:
        cm.mark(*dest, "@", "rec")
        return " @ o on X"
    if pred == dest:
        cm.mark(*dest, "*", "pred")
        return " * + on X"
    return ""


def _side_km(cross_km: float) -> str:
    """A crossrange (km, left of the track positive) as the pilot says it."""
    if abs(cross_km) < 0.5:
        return "on track"
    return f"{_fmt_km(abs(cross_km))} km {'left' if cross_km > 0 else 'right'}"


# ---------------------------------------------------------------- instruments


class NearLimit:
    """Sim time spent near (≥ `fraction` of) and over a limit, from the states."""

    def __init__(self, limit: float, fraction: float = 0.9):
        self.limit, self.fraction = limit, fraction
        self.near_s = self.over_s = 0.0
        self._t = None

    def update(self, t_s: float, value: float) -> None:
        if self._t is not None and t_s < self._t:
            self.near_s = self.over_s = 0.0  # the sim was reset
        if self._t is not None and t_s > self._t:
            dt = t_s - self._t
            if value >= self.fraction * self.limit:
                self.near_s += dt
            if value > self.limit:
                self.over_s += dt
        self._t = t_s


def bar(value: float, limit: float, width: int, full_scale: float = 1.25) -> list[tuple[str, str]]:
    """[████····|··]: the value against its limit (the '|'), up to full_scale × limit."""
    width = max(width, 4)
    top = limit * full_scale
    filled = max(0, min(width, round(value / top * width))) if top > 0 else 0
    at = min(width - 1, round(width / full_scale)) if top > 0 else width - 1
    style = "ok" if value < 0.8 * limit else "caution" if value <= limit else "alert"
    out = []
    for i in range(width):
        if i == at:
            out.append(("|", "value"))
        else:
            out.append(("█" if i < filled else "·", style if i < filled else "dim"))
    return [("[", "dim"), *out, ("]", "dim")]


def _num(v: float, digits: int = 0) -> str:
    return f"{v:,.{digits}f}"


def _thermal_lines(s, limits: Limits, width: int) -> list[list[tuple[str, str]]]:
    """The heat rate against its limit, the temperatures, and the heat load."""
    lines: list[list[tuple[str, str]]] = []
    L = lambda *segs: lines.append(list(segs))
    q = s.heat_rate_wpm2 / 1e4
    if limits.heat_wpm2:
        L(
            ("HEAT  ", "label"),
            (f"{q:5.1f} W/cm² ", "value"),
            *bar(s.heat_rate_wpm2, limits.heat_wpm2, max(4, width - 22)),
        )
    else:
        L(("HEAT  ", "label"), (f"{q:5.1f} W/cm²", "value"), ("  (no limit)", "dim"))
    t_rad = s.rad_eq_temp_k
    if limits.temp_k:
        st = (
            "ok"
            if t_rad < 0.95 * limits.temp_k
            else "caution"
            if t_rad <= limits.temp_k
            else "alert"
        )
        L(
            ("TEMP  ", "label"),
            (f"{_num(t_rad):>5} K", st),
            (f" / {_num(limits.temp_k)} K", "dim"),
            (f" sink {_num(s.heatsink_temp_k)}", ""),
        )
    else:
        L(
            ("TEMP  ", "label"),
            (f"{_num(t_rad):>5} K", "value"),
            (f" rad-eq, sink {_num(s.heatsink_temp_k)} K", ""),
        )
    L(
        ("      ", ""),
        (f"{s.heat_load_jpm2 / 1e7:.2f} kJ/cm²", "value"),
        (" heat load so far", "dim"),
    )
    return lines


def instrument_lines(
    state,
    limits: Limits,
    command=None,
    load_time: NearLimit | None = None,
    status=None,
    width: int = 34,
) -> list[list[tuple[str, str]]]:
    """The instrument panel: one list of (text, style) per line, each ≤ width."""
    if state is None:
        return [[("waiting for sim/state", "dim")]]
    s = state
    lines: list[list[tuple[str, str]]] = []
    L = lambda *segs: lines.append(list(segs))
    L(
        ("ALT   ", "label"),
        (f"{s.alt_m / 1000:7.1f} km", "value"),
        (f"  {_num(s.alt_m / FT_M)} ft", ""),
    )
    L(
        ("SPEED ", "label"),
        (f"{_num(s.speed_mps):>7} m/s", "value"),
        (f" {_num(s.speed_mps / MPH_MPS)} mph", ""),
    )
    L(("γ     ", "label"), (f"{s.fpa_deg:+7.2f}°", "value"), (f"   hdg {s.heading_deg:5.1f}°", ""))
    bw = max(6, width - 16)
    L(("LOAD  ", "label"), (f"{s.load_g:4.1f} g ", "value"), *bar(s.load_g, limits.load_g, bw))
    if load_time is not None:
        L(
            ("      ", ""),
            (f"limit {limits.load_g:g} g  near {load_time.near_s:.1f} s", "dim"),
            *([(f"  over {load_time.over_s:.1f} s", "alert")] if load_time.over_s > 0 else []),
        )
    lines += _thermal_lines(s, limits, width)
    if s.range_to_go_m is not None:
        L(
            ("TO GO ", "label"),
            (f"{_num(s.range_to_go_m / 1000)} km", "value"),
            (f" ({_num(s.range_to_go_m / MILE_M)} mi)", ""),
        )
    else:
        L(
            ("RANGE ", "label"),
            (f"{_num(s.range_m / 1000)} km", "value"),
            (" (no destination)", "dim"),
        )
    lines += miss_lines(command)
    rec_a = f" rec {command.alpha_deg:5.1f}" if command is not None else ""
    rec_b = f" rec {command.bank_deg:+6.1f}" if command is not None else ""
    L(
        ("α     ", "label"),
        (f"{s.alpha_deg:5.1f}°", "value"),
        (f" cmd {s.alpha_cmd_deg:5.1f}", ""),
        (rec_a, "rec"),
    )
    L(
        ("σ     ", "label"),
        (f"{s.bank_deg:+6.1f}°", "value"),
        (f" cmd {s.bank_cmd_deg:+6.1f}", ""),
        (rec_b, "rec"),
    )
    drag = (
        [("  drag body ", "dim"), ("towed (j drops it)" if s.drag_body_attached else "dropped", "")]
        if limits.drag_body
        else []
    )
    L(("PHASE ", "label"), (f"{s.phase}", "value"), *drag)
    clock = f"  ×{status.real_time_factor:.2f} {status.clock}" if status is not None else ""
    L(
        ("T+    ", "label"),
        (f"{s.t_ns * 1e-9:7.1f} s", "value"),
        (clock, ""),
        *([("  PAUSED", "caution")] if s.paused else []),
    )
    return [_clip(line, width) for line in lines]


def _km(m: float) -> str:
    """A distance for the miss line: 0.2 km, 12.3 km, 612 km, 1,234 km."""
    km = abs(m) / 1000.0
    return f"{km:.1f} km" if km < 100.0 else f"{km:,.0f} km"


def miss_words(along_m: float | None, cross_m: float | None) -> str:
    """A landing against the destination in a pilot's words: "12.3 km long, 4.1 km left"
    (along the ground track: long or short; across it: left or right of the destination).
    A part under MISS_ON_M is left out; both under it: "on target"."""
    parts = []
    if along_m is not None and abs(along_m) >= MISS_ON_M:
        parts.append(f"{_km(along_m)} {'long' if along_m > 0 else 'short'}")
    if cross_m is not None and abs(cross_m) >= MISS_ON_M:
        parts.append(f"{_km(cross_m)} {'right' if cross_m > 0 else 'left'}")
    return ", ".join(parts) or "on target"


def _miss_style(miss_m: float | None) -> str:
    if miss_m is None:
        return "dim"
    return "ok" if miss_m <= MISS_OK_M else "caution" if miss_m <= MISS_CAUTION_M else "alert"


def miss_lines(command) -> list[list[tuple[str, str]]]:
    """Where the trim flown lands and where guidance's recommendation lands, against
    the destination: "MISS +now 12.3 km long, 4.1 km left" and "     orec 0.1 km short" (+
    and o: their markers on the map). None
    without a command, or without a destination."""
    if command is None or command.predicted_miss_m is None:
        return []
    if command.current_miss_m is not None:
        now = [
            ("+now ", "pred"),
            (
                miss_words(command.current_miss_along_m, command.current_miss_cross_m),
                _miss_style(command.current_miss_m),
            ),
        ]
    elif command.current_lat_deg is None and command.schema_version >= 3:
        now = [("+now ", "pred"), ("no landing (skips out)", "alert")]
    else:
        now = [("+now ", "pred"), ("?", "dim")]
    rec = [
        ("orec ", "rec"),
        (
            miss_words(command.miss_along_m, command.miss_cross_m),
            _miss_style(command.predicted_miss_m),
        ),
    ]
    if command.reason in M.NOT_REACHABLE_REASONS:
        rec.append((f" ({command.reason.replace('_', ' ')})", "caution"))
    return [[("MISS ", "label"), *now], [("     ", ""), *rec]]


class StrayWatch:
    """How long (sim time) the attitude flown has been off guidance's recommendation by
    more than the margins: σ by more than `bank_deg` or α by more than `alpha_deg`, and
    not closing (STRAY_CLOSING_DPS: the time a reversal is being flown does not count,
    nor reset the count). Counted only in the entry, not paused, against a steering answer (a command that
    holds a trim, `M.HOLD_REASONS`, recommends nothing); a sim reset starts it over."""

    def __init__(
        self, bank_deg: float = STRAY_BANK_DEG, alpha_deg: float = STRAY_ALPHA_DEG, after_s=STRAY_S
    ):
        self.bank_deg, self.alpha_deg, self.after_s = bank_deg, alpha_deg, after_s
        self.off_s = 0.0
        self.d_alpha_deg = self.d_bank_deg = 0.0
        self._t: float | None = None

    @property
    def caution(self) -> bool:
        return self.off_s >= self.after_s

    def update(self, t_s: float, state, command) -> None:
        dt = 0.0 if self._t is None or t_s < self._t else t_s - self._t
        self._t = t_s
        if (
            command is None
            or command.reason in M.HOLD_REASONS
            or state.phase != "entry"
            or state.paused
        ):
            self.off_s = 0.0
            return
        da = state.alpha_deg - command.alpha_deg
        db = (state.bank_deg - command.bank_deg + 180.0) % 360.0 - 180.0
        closing = dt > 0.0 and (
            abs(self.d_bank_deg) - abs(db) >= STRAY_CLOSING_DPS * dt
            or abs(self.d_alpha_deg) - abs(da) >= STRAY_CLOSING_DPS * dt
        )
        self.d_alpha_deg, self.d_bank_deg = da, db
        off = abs(db) > self.bank_deg or abs(da) > self.alpha_deg
        if not off:
            self.off_s = 0.0
        elif not closing:
            self.off_s += dt


def _clip(segs, width):
    out, n = [], 0
    for text, style in segs:
        if n >= width:
            break
        text = text[: width - n]
        out.append((text, style))
        n += len(text)
    return out


def plain(lines) -> list[str]:
    return ["".join(t for t, _ in line) for line in lines]


# ---------------------------------------------------------------- warnings


@dataclass
class Situation:
    """What the warnings are decided from (the console's latest view)."""

    state: object = None
    footprint: object = None
    command: object = None
    state_age_s: float | None = None  # wall seconds since the last sim/state
    command_age_s: float | None = None  # since the last guidance/command (None: never)
    guidance_expected: bool = True
    holder: str | None = None  # who holds control
    me: str = ""
    autopilot_id: str = "autopilot"
    observer: bool = False
    outcome: str | None = None  # the sim's terminal event, if any
    note: str = ""  # the last thing the console was told (a rejection)
    sim_gone: bool = False  # the sim's liveliness token went away
    stray: StrayWatch | None = None  # the attitude flown against the recommendation

    @classmethod
    def of(cls, snap: dict, link) -> "Situation":
        """From a console link's `snapshot()` and the link's own settings (who it is)."""
        return cls(
            state=snap["state"],
            footprint=snap["footprint"],
            command=snap["command"],
            state_age_s=snap["state_age_s"],
            command_age_s=snap["command_age_s"],
            guidance_expected=link.guidance_expected,
            holder=snap["holder"],
            me=link.pilot_id,
            autopilot_id=link.autopilot_id,
            observer=link.observer,
            outcome=snap["outcome"],
            note=snap["note"],
            sim_gone=snap["sim_gone"],
            stray=snap["stray"],
        )


def role_of(link) -> str:
    """PILOT (this console flies), AUTOPILOT (the standby flies), OBSERVER (another does,
    or nobody)."""
    if link.holds:
        return "PILOT"
    if link.holder is not None and link.holder == link.autopilot_id:
        return "AUTOPILOT"
    return "OBSERVER"


GUIDANCE_LOST_S = 3.0
STATE_LOST_S = 2.0


def warnings(sit: Situation, limits: Limits) -> list[tuple[str, str]]:
    """(level, text), most urgent first; level alert | caution | info."""
    out: list[tuple[str, str]] = []
    s = sit.state
    ended = sit.outcome is not None or (s is not None and s.phase == "ended")
    if sit.sim_gone and not ended:
        out.append(("alert", "SIM GONE: the sim node left the session (q quits)"))
    elif s is None:
        out.append(("info", "waiting for the sim"))
    elif (
        not ended
        and not sit.sim_gone
        and sit.state_age_s is not None
        and sit.state_age_s > STATE_LOST_S
        and not s.paused
    ):
        out.append(("alert", f"SIM SILENT: no state for {sit.state_age_s:.0f} s"))
    if s is not None and not ended:
        if s.load_g > limits.load_g:
            out.append(("alert", f"LOAD {s.load_g:.1f} g OVER the {limits.load_g:g} g limit"))
        elif s.load_g >= 0.8 * limits.load_g:
            out.append(
                ("caution", f"LOAD {s.load_g:.1f} g approaching the {limits.load_g:g} g limit")
            )
        if limits.heat_wpm2:
            q, ql = s.heat_rate_wpm2 / 1e4, limits.heat_wpm2 / 1e4
            if s.heat_rate_wpm2 > limits.heat_wpm2:
                out.append(("alert", f"HEAT {q:.0f} W/cm² OVER the {ql:.0f} W/cm² limit"))
            elif s.heat_rate_wpm2 >= 0.8 * limits.heat_wpm2:
                out.append(("caution", f"HEAT {q:.0f} W/cm² approaching {ql:.0f} W/cm²"))
        v_circ = math.sqrt(limits.mu_m3ps2 / (limits.radius_m + s.alt_m))
        ratio = s.speed_mps / v_circ
        if s.fpa_deg > 0.0 and ratio >= 0.9:
            out.append(
                (
                    "alert" if ratio >= 1.0 else "caution",
                    f"SKIP-OUT RISK: climbing at {ratio:.2f} × circular speed",
                )
            )
    fp, cmd = sit.footprint, sit.command
    if not ended and s is not None and s.phase == "entry":
        if fp is not None and fp.destination_inside is False:
            out.append(
                (
                    "alert",
                    "DESTINATION OUTSIDE THE FOOTPRINT"
                    + (f" ({cmd.reason})" if cmd is not None and cmd.reason else ""),
                )
            )
        elif cmd is not None and not cmd.reachable and cmd.reason in M.NOT_REACHABLE_REASONS:
            out.append(("caution", f"destination at the footprint's edge: {cmd.reason or '?'}"))
        st_w = sit.stray
        if st_w is not None and st_w.caution and sit.holder == sit.me and sit.me and cmd:
            what = (
                f"σ {s.bank_deg:+.0f}° (rec {cmd.bank_deg:+.0f}°)"
                if abs(st_w.d_bank_deg) > st_w.bank_deg
                else f"α {s.alpha_deg:.0f}° (rec {cmd.alpha_deg:.0f}°)"
            )
            out.append(("caution", f"OFF GUIDANCE {st_w.off_s:.0f} s: {what}"))
        if sit.guidance_expected and (
            sit.command_age_s is None or sit.command_age_s > GUIDANCE_LOST_S
        ):
            age = (
                "no command yet"
                if sit.command_age_s is None
                else f"no command for {sit.command_age_s:.0f} s"
            )
            out.append(
                ("alert" if sit.command_age_s is not None else "caution", f"GUIDANCE LOST: {age}")
            )
    if ended:
        out.append(("info", f"ENTRY ENDED: {sit.outcome or 'ended'} (q quits)"))
    elif s is not None and s.paused:
        out.append(("info", "PAUSED (p resumes)"))
    if sit.holder == sit.me and sit.me:
        pass
    elif sit.holder is not None and sit.holder == sit.autopilot_id:
        out.append(("info", "AUTOPILOT has control (a takes it back)"))
    elif sit.observer:
        out.append(("info", f"OBSERVER: control held by {sit.holder or 'nobody'}"))
    else:
        out.append(
            (
                "info",
                f"control held by {sit.holder or 'nobody'}: t takes it when free, "
                f"or the holder hands over (h)",
            )
        )
    if sit.note:
        out.append(("caution", sit.note))
    order = {"alert": 0, "caution": 1, "info": 2}
    return sorted(out, key=lambda w: order[w[0]])
