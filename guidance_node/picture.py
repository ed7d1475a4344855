"""The footprint as a picture (`reentry footprint --png`): the lecture's Fig. 22.

The reachable area filled; the lines of constant α (solid) and of constant σ
(dashed), each labelled where its label overlaps no other (`place_labels`); the
destination, where the trim flown lands and where guidance's recommendation
lands; the trims that land over a limit; the edges of Fig. 21 named.

By default the axes are downrange and crossrange in km from the vehicle along its
ground track (great-circle along- and across-track distances, `TrackFrame`), at
equal scales, left of the track up, with the vehicle and its heading drawn: the
view of Wingrove & Coate's display. `axes="latlon"` draws longitude and latitude
in degrees instead (scaled by cos latitude, so that a degree of each is the same
distance at the middle of the map).

A bank-only footprint (`footprint.bank_only_footprint`) draws its two
constant-bank lines (each sign held) solid and its rungs of constant |σ|,
between which the reversals land, dashed.

matplotlib is imported inside `draw`: it costs ~0.3 s, and only pictures need it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from guidance_node.footprint import Footprint, unwrap_lon

AXES = ("track", "latlon")
COLORS = {
    "area": "#d8e6f3",
    "outline": "#1f3b73",
    "alpha": "#1f77b4",
    "bank": "#c0392b",
    "dest": "#e67e22",
    "rec": "#27ae60",
    "over": "0.55",
}
EDGE_NOTES = {
    "short": "g / heating limit",
    "long": "max L/D",
    "left": "max manoeuvre",
    "right": "max manoeuvre",
}


@dataclass(frozen=True, kw_only=True)
class Projection:
    """(lat, lon) → the picture's (x, y), and what the axes say."""

    axes: str
    fp: Footprint

    def __call__(self, lat_deg, lon_deg):
        lat, lon = np.asarray(lat_deg, float), np.asarray(lon_deg, float)
        if self.axes == "latlon":
            return unwrap_lon(lon, self.fp.plane.lon0), lat
        along, cross = self.fp.frame.coords(lat, lon)
        return along / 1000.0, -cross / 1000.0  # left of the track up

    @property
    def labels(self) -> tuple[str, str]:
        if self.axes == "latlon":
            return "longitude (deg)", "latitude (deg)"
        return (
            "downrange along the ground track (km)",
            "crossrange, left of the track + (km)",
        )


def _line_label(c: dict, fp: Footprint, which: str) -> str:
    if which == "alpha":
        return f"α {c['alpha_deg']:.0f}°"
    if fp.bank_only:
        return f"|σ| {abs(c['bank_deg']):.0f}°"
    return f"σ {c['bank_deg']:+.0f}°"


def place_labels(ax, renderer, items, taken=()) -> list:
    """Each label of `items` [(text, xs, ys, colour)] placed on its line where its box
    overlaps no other placed box nor `taken` (display-coordinate boxes): at the middle
    of the line first, then farther along it, then a little beside it; a smaller font
    when nothing fits. Returns the matplotlib Text objects, every label placed."""
    boxes = list(taken)
    out = []
    fractions = [0.5, 0.35, 0.65, 0.2, 0.8, 0.1, 0.9, 0.05, 0.95, 0.0, 1.0]
    offsets = [(0, 0), (0, 7), (0, -7), (7, 0), (-7, 0), (0, 14), (0, -14)]
    ax_box = ax.get_window_extent(renderer)
    for text, xs, ys, colour in items:
        pts = np.column_stack([xs, ys])
        seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        placed = None
        for size in (7, 6, 5):
            for f in fractions:
                x, y = (
                    (np.interp(f * s[-1], s, pts[:, 0]), np.interp(f * s[-1], s, pts[:, 1]))
                    if s[-1] > 0
                    else pts[0]
                )
                for dx, dy in offsets:
                    t = ax.annotate(
                        text,
                        (x, y),
                        xytext=(dx, dy),
                        textcoords="offset points",
                        fontsize=size,
                        color=colour,
                        ha="center",
                        va="center",
                        zorder=9,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85),
                    )
                    b = t.get_window_extent(renderer).expanded(1.05, 1.1)
                    inside = (
                        b.x0 >= ax_box.x0
                        and b.x1 <= ax_box.x1
                        and b.y0 >= ax_box.y0
                        and b.y1 <= ax_box.y1
                    )
                    if inside and not any(b.overlaps(o) for o in boxes):
                        placed = (t, b)
                        break
                    t.remove()
                if placed:
                    break
            if placed:
                break
        if placed is None:
            raise RuntimeError(f"footprint picture: no room for the label {text!r}")
        boxes.append(placed[1])
        out.append(placed[0])
    return out


def _contour_items(fp: Footprint, proj: Projection) -> list:
    """The labels to place: every line with a valid run, at its longest run."""
    items = []
    for which, contours in (("alpha", fp.contours_alpha), ("bank", fp.contours_bank)):
        for c in contours:
            if not c["lines"]:
                continue
            longest = max(c["lines"], key=len)
            xs, ys = proj([p[0] for p in longest], [p[1] for p in longest])
            items.append((_line_label(c, fp, which), xs, ys, COLORS[which]))
    return items


def _draw_area_and_lines(ax, fp: Footprint, proj: Projection) -> None:
    for ring in fp.boundaries:
        x, y = proj([p[0] for p in ring], [p[1] for p in ring])
        ax.fill(x, y, facecolor=COLORS["area"], edgecolor="none", zorder=0)
    if fp.boundary:
        b = fp.boundary + fp.boundary[:1]
        x, y = proj([p[0] for p in b], [p[1] for p in b])
        ax.plot(x, y, color=COLORS["outline"], lw=1.6, zorder=3, label="reachable area")
    for c in fp.contours_alpha:
        for line in c["lines"]:
            x, y = proj([p[0] for p in line], [p[1] for p in line])
            ax.plot(x, y, color=COLORS["alpha"], lw=1.0, zorder=2)
    for c in fp.contours_bank:
        for line in c["lines"]:
            x, y = proj([p[0] for p in line], [p[1] for p in line])
            ax.plot(x, y, color=COLORS["bank"], lw=0.8, ls="--", zorder=2)
    g = fp.grid
    bad = ~g.valid & g.landed
    if bad.any():
        x, y = proj(g.lat_deg[bad], g.lon_deg[bad])
        ax.plot(x, y, "x", color=COLORS["over"], ms=4, zorder=1, label="lands over a limit")
    if fp.bank_only:
        ax.plot([], [], color=COLORS["alpha"], lw=1.0, label="constant σ, each sign held")
        ax.plot([], [], color=COLORS["bank"], lw=0.8, ls="--", label="constant |σ|, reversals")
    else:
        ax.plot([], [], color=COLORS["alpha"], lw=1.0, label="constant α")
        ax.plot([], [], color=COLORS["bank"], lw=0.8, ls="--", label="constant roll angle σ")


def _draw_points(ax, fp: Footprint, st, proj: Projection) -> None:
    c = fp.current
    x, y = proj(c["landing_lat_deg"], c["landing_lon_deg"])
    ax.plot(
        x,
        y,
        "P",
        color="black",
        ms=9,
        zorder=10,
        label=f"trim flown lands (α {c['alpha_deg']:.0f}°, σ {c['bank_deg']:+.0f}°)",
    )
    if fp.destination is not None:
        x, y = proj(*fp.destination)
        where = "reached" if fp.destination_inside else "out of reach"
        ax.plot(
            x, y, "*", color=COLORS["dest"], ms=16, mec="black", zorder=11,
            label=f"destination ({where})",
        )  # fmt: skip
    if st is not None:
        x, y = proj(st.predicted_lat_deg, st.predicted_lon_deg)
        ax.plot(
            x,
            y,
            "o",
            mfc="none",
            mec=COLORS["rec"],
            mew=2,
            ms=13,
            zorder=12,
            label=f"recommended α {st.alpha_deg:.1f}°, σ {st.bank_deg:+.1f}° lands "
            f"{st.predicted_miss_m / 1000:.2f} km from it",
        )


def _edge_boxes(ax, renderer, fp: Footprint, proj: Projection, taken: list) -> None:
    """The edges of Fig. 21 named, outward from the middle of the area, clear of the
    boxes already taken (appended to)."""
    if not fp.has_lift or not fp.edges:
        return
    at: dict[tuple, list[str]] = {}
    for name, e in fp.edges.items():
        at.setdefault((e["lat_deg"], e["lon_deg"], e["alpha_deg"], e["bank_deg"]), []).append(
            EDGE_NOTES[name]
        )
    g = fp.grid
    cx, cy = proj(g.lat_deg[g.valid], g.lon_deg[g.valid]) if g.valid.any() else proj(0.0, 0.0)
    cx, cy = float(np.mean(cx)), float(np.mean(cy))
    for (la, lo, a, b), names in at.items():
        x, y = proj(la, lo)
        x, y = float(x), float(y)
        dx, dy = x - cx, y - cy
        n = math.hypot(dx, dy) or 1.0
        trim = f"σ {b:+.0f}°" if fp.bank_only else f"α {a:.0f}°, σ {b:+.0f}°"
        # outward from the middle first, then turned toward the inside of the axes
        ux, uy = dx / n, dy / n
        tries = [(r * ux, r * uy) for r in (26, 40, 54)]
        tries += [(r * ux, -r * abs(uy) if uy > 0 else r * abs(uy)) for r in (26, 40)]
        tries += [(-r * ux, r * uy) for r in (26, 40)]
        ax_box = ax.get_window_extent(renderer)
        for k, (ox, oy) in enumerate(tries):
            t = ax.annotate(
                " / ".join(dict.fromkeys(names)) + f"\n({trim})",
                (x, y),
                fontsize=7,
                color=COLORS["outline"],
                xytext=(ox, oy),
                textcoords="offset points",
                ha="left" if ox >= 0 else "right",
                va="bottom" if oy >= 0 else "top",
                arrowprops=dict(arrowstyle="-", color=COLORS["outline"], lw=0.6),
                zorder=8,
            )
            box = t.get_window_extent(renderer)
            inside = ax_box.x0 <= box.x0 and box.x1 <= ax_box.x1 and ax_box.y0 <= box.y0
            inside = inside and box.y1 <= ax_box.y1
            if (inside and not any(box.overlaps(o) for o in taken)) or k == len(tries) - 1:
                taken.append(box)
                break
            t.remove()


def _frame_axes(ax, fp: Footprint, proj: Projection) -> None:
    if proj.axes == "latlon":
        c = max(math.cos(math.radians(fp.plane.lat0)), 0.2)
        ax.set_aspect(1.0 / c)
    else:
        ax.set_aspect("equal")
        # the vehicle and its heading at the origin
        ax.plot(0.0, 0.0, marker=">", color="black", ms=9, zorder=10, label="vehicle, heading")
    ax.margins(0.1)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    side = max(x1 - x0, y1 - y0, 1.0)
    # a footprint of one line or one point: each side at least 30 % of the other
    if x1 - x0 < 0.3 * side:
        xm = 0.5 * (x0 + x1)
        ax.set_xlim(xm - 0.15 * side, xm + 0.15 * side)
    if y1 - y0 < 0.3 * side:
        ym = 0.5 * (y0 + y1)
        ax.set_ylim(ym - 0.15 * side, ym + 0.15 * side)
    xl, yl = proj.labels
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.grid(True, lw=0.3, color="0.85")


def _marker_box(ax, x, y, half_px: float = 9.0):
    """The display box a marker covers (its label-free zone)."""
    from matplotlib.transforms import Bbox

    px, py = ax.transData.transform((float(x), float(y)))
    return Bbox.from_extents(px - half_px, py - half_px, px + half_px, py + half_px)


def title_of(fp: Footprint, name: str) -> str:
    """What a reader needs: the scenario, what the area is, what the vehicle steers."""
    what = (
        f"bank only at α {fp.alphas_deg[0]:.0f}°, with reversals"
        if fp.bank_only
        else "constant trims α, σ"
        if fp.has_lift
        else "no lift: one landing point"
    )
    return f"{name}: where it can land ({what}; lecture Fig. 22)"


def draw(fp: Footprint, st, path: str, title: str = "", axes: str = "track") -> list:
    """The picture of footprint `fp` and the recommendation `st` (a Steering, or None)
    as a PNG at `path`. Returns the contour labels' display boxes (for tests)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if axes not in AXES:
        raise ValueError(f"axes {axes!r}: one of {', '.join(AXES)}")
    proj = Projection(axes=axes, fp=fp)
    fig, ax = plt.subplots(figsize=(13, 7.5))
    _draw_area_and_lines(ax, fp, proj)
    _draw_points(ax, fp, st, proj)
    _frame_axes(ax, fp, proj)
    ax.set_title(title_of(fp, title), fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.9)
    fig.tight_layout()
    renderer = fig.canvas.get_renderer()
    markers = [
        _marker_box(ax, *proj(lat, lon))
        for lat, lon in (
            [(fp.current["landing_lat_deg"], fp.current["landing_lon_deg"])]
            + ([fp.destination] if fp.destination is not None else [])
            + ([(st.predicted_lat_deg, st.predicted_lon_deg)] if st is not None else [])
        )
    ]
    labels = place_labels(ax, renderer, _contour_items(fp, proj), markers)
    boxes = [t.get_window_extent(renderer) for t in labels]
    _edge_boxes(ax, renderer, fp, proj, list(boxes))
    fig.savefig(path, dpi=110, bbox_inches="tight")  # the legend beside the axes, whole
    plt.close(fig)
    return [(t.get_text(), b) for t, b in zip(labels, boxes)]
