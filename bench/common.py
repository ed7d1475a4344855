"""Shared helpers of the benchmarks: a best-of timer and the result table.

Not a benchmark itself (only modules named bench_* are run).
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass
from typing import Any, Callable


def best_of(
    run: Callable[..., Any],
    setup: Callable[[], tuple] | None = None,
    repeats: int = 5,
    budget_s: float = 5.0,
):
    """(best seconds, result of the last run, all times) of `run(*setup())`.

    `setup` (not timed) makes fresh inputs for each repeat, for kernels that
    work in place. Stops early once `budget_s` is spent (after 2 repeats at
    least), so a slow case cannot blow the run's time budget.
    """
    times = []
    out = None
    for i in range(repeats):
        args = setup() if setup is not None else ()
        t0 = time.perf_counter()
        out = run(*args)
        times.append(time.perf_counter() - t0)
        if i >= 1 and sum(times) > budget_s:
            break
    return min(times), out, times


@dataclass
class Row:
    what: str
    value: float | None
    unit: str
    ratio: str = ""  # the same-run baseline, or the ratio against it
    target: str = ""
    ok: bool | None = None  # None: no target

    @property
    def mark(self) -> str:
        return "" if self.ok is None else ("PASS" if self.ok else "MISS")


def per_call_ms(fn, n: int) -> float:
    """ms per call of fn(), from the best of 5 rounds of n calls."""

    def run():
        for _ in range(n):
            fn()

    best, _, _ = best_of(run, repeats=5)
    return best / n * 1e3


def fmt(v: float | None) -> str:
    """3 significant digits; whole numbers from 100 up; e-notation beyond 1e6 or below 1e-3."""
    if v is None:
        return "-"
    a = abs(v)
    if a == 0:
        return "0"
    if a >= 1e6 or a < 1e-3:
        return f"{v:#.3g}"
    if a >= 100:
        return f"{v:.0f}"
    return f"{v:#.3g}"


def print_table(title: str, rows: list[Row], notes: list[str] = ()) -> None:
    head = ("what", "value", "unit", "baseline / ratio", "target", "")
    cells = [(r.what, fmt(r.value), r.unit, r.ratio, r.target, r.mark) for r in rows]
    widths = [max(len(str(c[i])) for c in [head, *cells]) for i in range(len(head))]
    align = ("<", ">", "<", "<", "<", "<")

    def line(c):
        return "  ".join(f"{str(v):{a}{w}}" for v, a, w in zip(c, align, widths)).rstrip()

    print(title)
    print(line(head))
    print("  ".join("-" * w for w in widths))
    for c in cells:
        print(line(c))
    missed = [r.what for r in rows if r.ok is False]
    n_t = sum(r.ok is not None for r in rows)
    print()
    if missed:
        print(f"*** MISS: {len(missed)} of {n_t} targets missed: " + "; ".join(missed))
    else:
        print(f"all {n_t} targets PASS")
    for n in notes:
        print(f"  note: {n}")


def machine_line() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for ln in f:
                if ln.startswith("model name"):
                    cpu = ln.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = "load %.2f %.2f %.2f" % os.getloadavg()
    except OSError:
        load = ""
    return f"{cpu}, {os.cpu_count()} cpu, {load}, Python {platform.python_version()}"
