"""A Figure as a PNG: every axis labelled with its unit, a legend wherever there are
several lines, the lecture's values drawn and labelled, and line styles and hatches
that survive grey printing (colour is never the only difference)."""

from __future__ import annotations

import math

from reentry.figures.figure import Figure, Panel

STYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)))
MARKERS = ("o", "s", "^", "D", "v")
COLOURS = ("#1b4f9c", "#c0392b", "#2e7d32", "#6a1b9a", "#ef6c00")
HATCHES = ("", "//", "..", "xx")


def _panel(ax, p: Panel) -> None:
    if p.bars is not None:
        n = len(p.bars.series)
        width = 0.8 / n
        for i, (label, values) in enumerate(p.bars.series):
            xs = [k + (i - (n - 1) / 2) * width for k in range(len(p.bars.categories))]
            ax.bar(
                xs,
                values,
                width,
                label=label,
                color=COLOURS[i // 2 % len(COLOURS)],
                alpha=0.45 if i % 2 == 0 else 0.9,
                hatch=HATCHES[i % len(HATCHES)],
                edgecolor="black",
                linewidth=0.6,
            )
        ax.set_xticks(range(len(p.bars.categories)), p.bars.categories)
    for i, c in enumerate(p.curves):
        k = i % len(COLOURS)
        ax.plot(
            c.x,
            c.y,
            linestyle="--" if c.dashed else STYLES[k],
            color=COLOURS[k],
            marker=None if len(c.x) > 40 else MARKERS[k],
            markersize=4,
            linewidth=1.6,
            label=c.label,
        )
    if p.log_y:
        ax.set_yscale("log")
    for m in p.marks:
        if m.x is None:
            ax.axhline(m.y, color="0.35", linewidth=1.0, linestyle=(0, (2, 2)))
            ax.annotate(
                m.text,
                (0.01, m.y),
                xycoords=("axes fraction", "data"),
                xytext=(0, 3),
                textcoords="offset points",
                fontsize=8,
                color="0.2",
            )
        elif m.y is None:
            ax.axvline(m.x, color="0.35", linewidth=1.0, linestyle=(0, (2, 2)))
            ax.annotate(
                m.text,
                (m.x, 0.98),
                xycoords=("data", "axes fraction"),
                xytext=(3, 0),
                textcoords="offset points",
                fontsize=8,
                color="0.2",
                rotation=90,
                va="top",
            )
        else:
            ax.plot([m.x], [m.y], marker="*", markersize=12, color="black", linestyle="none")
            ax.annotate(
                m.text,
                (m.x, m.y),
                xytext=(-6, 6),
                textcoords="offset points",
                fontsize=8,
                ha="right",
            )
    ax.set_title(p.title, fontsize=10)
    ax.set_xlabel(p.x_label)
    ax.set_ylabel(p.y_label)
    ax.grid(True, which="both", color="0.88", linewidth=0.6)
    if len(p.curves) + (len(p.bars.series) if p.bars else 0) > 1:
        ax.legend(fontsize=8, framealpha=0.9)
    if p.note:
        ax.annotate(
            p.note, (0.99, 0.02), xycoords="axes fraction", ha="right", fontsize=8, color="0.25"
        )


def draw(fig: Figure, path: str) -> None:
    """The figure's panels side by side as a PNG at path (a figure drawn elsewhere,
    with `image`, is left to its own drawing)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, len(fig.panels))
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    f, axes = plt.subplots(rows, cols, figsize=(7.5 * cols, 5.0 * rows), squeeze=False)
    for ax, p in zip(axes.flat, fig.panels):
        _panel(ax, p)
    for ax in list(axes.flat)[len(fig.panels) :]:
        ax.set_visible(False)
    f.suptitle(f"Fig. {fig.number}: {fig.title}", fontsize=12, fontweight="bold")
    f.tight_layout()
    f.savefig(path, dpi=110)
    plt.close(f)
