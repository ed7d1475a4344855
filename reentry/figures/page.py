"""index.html: every figure, with the table of the lecture's values against the
model's beneath it (built from the very Rows the check functions return)."""

from __future__ import annotations

import html

from reentry.figures.figure import CURVE_ONLY, DEPARTS, Figure, Row

STYLE = """
body { font-family: sans-serif; max-width: 1150px; margin: 2em auto; color: #222; }
img { max-width: 100%; border: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0 2.4em; font-size: 0.9em; width: 100%; }
th, td { border: 1px solid #bbb; padding: 3px 7px; text-align: left; vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.pass { color: #1b5e20; font-weight: bold; } .fail { color: #b71c1c; font-weight: bold; }
.other { color: #555; } .note { color: #555; font-size: 0.92em; }
"""


def number(v: float | None, unit: str = "") -> str:
    """A table cell's number: four significant figures, thousands separated."""
    if v is None:
        return ""
    if v != v:
        return "n/a"
    if v in (float("inf"), float("-inf")):
        return "∞" if v > 0 else "−∞"
    a = abs(v)
    if a >= 1e4:
        s = f"{v:,.0f}"
    elif a >= 100 or a == 0:
        s = f"{v:.4g}" if a < 1e3 else f"{v:,.0f}"
    else:
        s = f"{v:.4g}"
    return f"{s} {unit}".strip()


def verdict(r: Row) -> tuple[str, str]:
    """(text, css class) of a row's outcome."""
    if r.passed is True:
        return "pass", "pass"
    if r.passed is False:
        return "fail", "fail"
    return ("departs" if r.tolerance == DEPARTS else CURVE_ONLY), "other"


def _table(fig: Figure) -> str:
    head = ("quantity", "lecture", "simulated", "difference", "tolerance", "", "note")
    out = ["<table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"]
    for r in fig.rows:
        text, css = verdict(r)
        cells = (
            html.escape(r.quantity),
            html.escape(r.lecture),
            f'<td class="num">{html.escape(number(r.simulated, r.unit))}</td>',
            f'<td class="num">{html.escape(number(r.difference, r.unit))}</td>',
            html.escape(r.tolerance),
            f'<td class="{css}">{text}</td>',
            f'<td class="note">{html.escape(r.note)}</td>',
        )
        out.append(
            "<tr>" + "".join(c if c.startswith("<td") else f"<td>{c}</td>" for c in cells) + "</tr>"
        )
    out.append("</table>")
    return "\n".join(out)


def page(figs: list[Figure], images: dict[str, str], versions: str) -> str:
    """The whole page; images: figure number -> the PNG's name beside index.html."""
    n_rows = sum(1 for f in figs for r in f.rows if r.passed is not None)
    n_pass = sum(1 for f in figs for r in f.rows if r.passed)
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<title>The lecture's figures, from the simulator</title>",
        f"<style>{STYLE}</style></head><body>",
        "<h1>Spacecraft into planetary atmospheres (Etkin, 1961): the figures, "
        "from the simulator</h1>",
        f"<p>{n_pass} of {n_rows} values within their tolerance; {html.escape(versions)}.</p>",
        "<p>Each table sets the lecture's stated values beside the model's: <i>curve only</i> "
        "where the lecture gives a curve and no number, <i>departs</i> where the model "
        "does not reproduce it, with the reason.</p>",
    ]
    for f in figs:
        parts += [
            f"<h2 id='{f.slug}'>Fig. {html.escape(f.number)}: {html.escape(f.title)}</h2>",
            f"<p>{html.escape(f.caption)}</p>",
            f"<img src='{html.escape(images[f.number])}' alt='Fig. {html.escape(f.number)}'>",
            _table(f),
        ]
    parts.append("</body></html>")
    return "\n".join(parts)
