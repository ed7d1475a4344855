"""`reentry figures`: every figure's check run, drawn, and set in DIR/index.html."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from reentry.figures.checks import CHECKS
from reentry.figures.draw import draw
from reentry.figures.navigation import fig22
from reentry.figures.page import page, verdict
from simnode.sources import sources_digest


def add_args(ap) -> None:
    ap.add_argument("--out", default="out/figures", help="directory (default out/figures)")
    ap.add_argument(
        "--only",
        default=None,
        metavar="N,N",
        help=f"these figures only (of {', '.join(CHECKS)})",
    )


def main(args) -> int:
    wanted = list(CHECKS) if args.only is None else [n.strip() for n in args.only.split(",")]
    unknown = [n for n in wanted if n not in CHECKS]
    if unknown:
        print(
            f"reentry figures: no figure {', '.join(unknown)} (figures: {', '.join(CHECKS)})",
            file=sys.stderr,
        )
        return 2
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        print(f"reentry figures: --out {out}: {e}", file=sys.stderr)
        return 2
    figs, images = [], {}
    for i, n in enumerate(wanted, 1):
        t0 = time.perf_counter()
        name = f"fig{n}.png"
        fig = fig22(str(out / name)) if n == "22" else CHECKS[n]()
        if fig.image is None:
            draw(fig, str(out / name))
        figs.append(fig)
        images[n] = name
        counts = {}
        for r in fig.rows:
            counts[verdict(r)[0]] = counts.get(verdict(r)[0], 0) + 1
        summary = ", ".join(f"{v} {k}" for k, v in counts.items())
        print(
            f"[{i}/{len(wanted)}] Fig. {n}: {fig.title} ({summary}) "
            f"{time.perf_counter() - t0:.1f} s",
            flush=True,
        )
    (out / "index.html").write_text(
        page(figs, images, f"physics {sources_digest()}"), encoding="utf-8"
    )
    failed = [f.number for f in figs if not f.passed]
    print(
        f"{out / 'index.html'}: {len(figs)} figures"
        + (f"; outside their tolerance: Fig. {', '.join(failed)}" if failed else "")
    )
    return 1 if failed else 0
