"""The lecture's figures: every value each check function holds the model to is
within its tolerance (reentry/figures/: the tolerance and its reason beside each
row). `reentry figures` draws these same Figures and tabulates these same rows."""

import math

import pytest

from reentry.figures.checks import CHECKS
from reentry.figures.figure import CURVE_ONLY, DEPARTS


@pytest.mark.parametrize("number", list(CHECKS))
def test_every_held_value_is_within_its_tolerance(number):
    fig = CHECKS[number]()
    assert fig.rows, f"Fig. {number} holds nothing"
    held = [r for r in fig.rows if r.passed is not None]
    assert held, f"Fig. {number}: every row is curve only or departs"
    bad = [r for r in held if not r.passed]
    assert not bad, "\n".join(
        f"Fig. {number} {r.quantity}: {r.simulated} {r.unit}, held to {r.reference} {r.tolerance}"
        for r in bad
    )
    for r in fig.rows:
        # a row that is shown but not held says why
        if r.passed is None:
            assert r.tolerance in (CURVE_ONLY, DEPARTS)
            assert r.tolerance == CURVE_ONLY or r.note
        if r.simulated is not None:
            assert not math.isnan(r.simulated), r.quantity
    for p in fig.panels:
        assert p.x_label and p.y_label and p.title
        assert p.curves or p.bars is not None
        # units on every axis: "(unit)", or a category axis
        assert "(" in p.y_label and ("(" in p.x_label or p.bars is not None), p


def test_the_departures_are_the_documented_ones():
    """A row the model does not reproduce is listed here with the lecture's claim; a
    new one, or one that starts to agree, changes this list on purpose."""
    departs = {
        (n, r.quantity)
        for n, f in ((n, CHECKS[n]()) for n in ("10", "17", "27"))
        for r in f.rows
        if r.tolerance == DEPARTS
    }
    assert departs == {
        ("10", "L/D 1/20 at that angle: its peak over the ballistic one"),
        ("17", "20 lb/ft²: peak stagnation temperature"),
        ("27", "heat sink: peak temperature"),
    }
