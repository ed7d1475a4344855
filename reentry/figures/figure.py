"""What a check function returns: a figure's curves and its table of lecture values
against simulated ones. Plain data, no drawing: `draw.py` makes the picture and
`page.py` the table."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CURVE_ONLY = "curve only"


@dataclass(frozen=True)
class Row:
    """One quantity: the lecture's statement, the simulated value, and whether they
    agree within the tolerance (None: the lecture gives a curve, no number)."""

    quantity: str
    lecture: str  # as the lecture states it, e.g. "almost 160 g"
    simulated: float | None
    unit: str
    reference: float | None  # the number the simulated one is held to
    tolerance: str
    passed: bool | None
    note: str = ""

    @property
    def difference(self) -> float | None:
        if self.simulated is None or self.reference is None:
            return None
        return self.simulated - self.reference


def within(
    quantity: str,
    lecture: str,
    simulated: float,
    unit: str,
    reference: float,
    rel: float | None = None,
    abs_: float | None = None,
    note: str = "",
) -> Row:
    """A row held to reference within a relative or an absolute tolerance."""
    if rel is not None:
        ok, tol = abs(simulated - reference) <= rel * abs(reference), f"±{rel * 100:g} %"
    else:
        ok, tol = abs(simulated - reference) <= abs_, f"±{abs_:g} {unit}".rstrip()
    return Row(quantity, lecture, float(simulated), unit, float(reference), tol, bool(ok), note)


def between(
    quantity: str,
    lecture: str,
    simulated: float,
    unit: str,
    lo: float,
    hi: float,
    reference: float | None = None,
    note: str = "",
) -> Row:
    """A row held to an interval (a bound the lecture's reading allows)."""
    ok = lo < simulated < hi
    tol = f"{lo:g} to {hi:g} {unit}".rstrip()
    return Row(quantity, lecture, float(simulated), unit, reference, tol, bool(ok), note)


DEPARTS = "departs (see note)"


def departs(quantity: str, lecture: str, simulated: float, unit: str, reference, note: str) -> Row:
    """The model does not reproduce the lecture's value, for the reason in the note:
    shown, not held (a known departure is not a pass, nor a test that fails)."""
    ref = None if reference is None else float(reference)
    return Row(quantity, lecture, float(simulated), unit, ref, DEPARTS, None, note)


def curve_only(quantity: str, lecture: str, simulated: float | None, unit: str, note="") -> Row:
    """The lecture gives a curve here, no number to hold the model to."""
    val = None if simulated is None else float(simulated)
    return Row(quantity, lecture, val, unit, None, CURVE_ONLY, None, note)


@dataclass(frozen=True)
class Curve:
    label: str
    x: tuple[float, ...]
    y: tuple[float, ...]
    dashed: bool = False  # an analytic or reference curve, beside the simulated ones

    @staticmethod
    def of(label, x, y, dashed=False) -> Curve:
        return Curve(label, tuple(np.asarray(x, float)), tuple(np.asarray(y, float)), dashed)


@dataclass(frozen=True)
class Mark:
    """A value the lecture states, drawn on the figure: a horizontal line (x None), a
    vertical line (y None) or a point."""

    text: str
    x: float | None = None
    y: float | None = None


@dataclass(frozen=True)
class Bars:
    """Grouped bars: one group per category, one bar per series."""

    categories: tuple[str, ...]
    series: tuple[tuple[str, tuple[float, ...]], ...]


@dataclass(frozen=True)
class Panel:
    title: str
    x_label: str
    y_label: str
    curves: tuple[Curve, ...] = ()
    marks: tuple[Mark, ...] = ()
    bars: Bars | None = None
    log_y: bool = False
    note: str = ""  # under the axes, e.g. why the axes are not of equal scale


@dataclass(frozen=True)
class Figure:
    number: str  # the lecture's: "7", "11"
    title: str
    caption: str  # the conditions, as the lecture gives them
    panels: tuple[Panel, ...]
    rows: tuple[Row, ...]
    image: str | None = field(default=None)  # a picture drawn elsewhere (Fig. 22's footprint)

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.rows if r.passed is not None)

    @property
    def slug(self) -> str:
        return "fig" + self.number.replace("/", "-").replace(" ", "")
