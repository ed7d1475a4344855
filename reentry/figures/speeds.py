"""Figs. 1 and 8: the planets' entry speeds, and βV² relative to Earth's.

Fig. 1 tabulates the circular and escape speeds (mph) at the four planets'
surfaces; Fig. 8 gives βV² relative to Earth at circular speed (the factor that
scales every deceleration of Figs. 6-10 between planets).
"""

from __future__ import annotations

from reentry.figures.figure import Bars, Figure, Panel, within
from reentry.figures.models import scale_height_m
from simnode.physics.constants import MPH_MPS
from simnode.physics.planets import PLANETS

# Fig. 8's printed table: at circular speed, and at escape speed (twice: V² doubles)
FIG8_CIRCULAR = {"venus": 0.99, "earth": 1.00, "mars": 0.083, "jupiter": 11.4}
FIG8_ESCAPE = {"venus": 1.98, "earth": 2.00, "mars": 0.166, "jupiter": 22.8}


def fig1() -> Figure:
    """The planets' radius and μ against the lecture's speeds, within 1.5 % (the
    table rounds; Jupiter's 'surface' is a choice)."""
    rows, circ, esc, lc, le = [], [], [], [], []
    for name, pl in PLANETS.items():
        vc = pl.circular_speed_mps() / MPH_MPS
        ve = pl.escape_speed_mps() / MPH_MPS
        circ.append(vc), esc.append(ve), lc.append(pl.lecture_circular_mph)
        le.append(pl.lecture_escape_mph)
        rows.append(
            within(
                f"{name.title()}: circular speed",
                f"{pl.lecture_circular_mph:,.0f} mph",
                vc,
                "mph",
                pl.lecture_circular_mph,
                rel=0.015,
            )
        )
        rows.append(
            within(
                f"{name.title()}: escape speed",
                f"{pl.lecture_escape_mph:,.0f} mph",
                ve,
                "mph",
                pl.lecture_escape_mph,
                rel=0.015,
            )
        )
    bars = Bars(
        tuple(n.title() for n in PLANETS),
        (
            ("circular, lecture", tuple(lc)),
            ("circular, model", tuple(circ)),
            ("escape, lecture", tuple(le)),
            ("escape, model", tuple(esc)),
        ),
    )
    return Figure(
        "1",
        "Entry speeds at the planets",
        "Circular and escape speeds at the surface, from each planet's radius and μ "
        "(simnode/physics/planets.py), against the lecture's table.",
        (Panel("Speed at the surface", "planet", "speed (mph)", bars=bars),),
        tuple(rows),
    )


def fig8() -> Figure:
    """βV² relative to Earth at circular speed, from the lecture's own β (its 1961
    atmospheres) and Fig. 1 speeds; 5 %: the printed table itself is rounded
    (0.392 × (8,000/17,700)² = 0.080 against its 0.083)."""
    b_e = 1.0 / scale_height_m("earth")
    v_e = PLANETS["earth"].lecture_circular_mph
    rows, rc, re, lc, le = [], [], [], [], []
    for name, pl in PLANETS.items():
        b = 1.0 / scale_height_m(name)
        c = b * pl.lecture_circular_mph**2 / (b_e * v_e**2)
        e = b * pl.lecture_escape_mph**2 / (b_e * v_e**2)
        rc.append(c), re.append(e), lc.append(FIG8_CIRCULAR[name]), le.append(FIG8_ESCAPE[name])
        rows.append(
            within(
                f"{name.title()}: βV² / Earth's, circular",
                f"{FIG8_CIRCULAR[name]:g}",
                c,
                "",
                FIG8_CIRCULAR[name],
                rel=0.05,
            )
        )
        rows.append(
            within(
                f"{name.title()}: βV² / Earth's, escape",
                f"{FIG8_ESCAPE[name]:g}",
                e,
                "",
                FIG8_ESCAPE[name],
                rel=0.05,
            )
        )
    bars = Bars(
        tuple(n.title() for n in PLANETS),
        (
            ("circular, lecture", tuple(lc)),
            ("circular, model", tuple(rc)),
            ("escape, lecture", tuple(le)),
            ("escape, model", tuple(re)),
        ),
    )
    return Figure(
        "8",
        "βV² relative to Earth",
        "β = 1/H of each planet's 1961 exponential atmosphere (simnode/physics/"
        "atmosphere.py) and the lecture's Fig. 1 speeds; Earth at circular speed = 1.",
        (
            Panel(
                "βV² relative to Earth at circular speed",
                "planet",
                "βV² / (βV²) Earth, circular",
                bars=bars,
                log_y=True,
            ),
        ),
        tuple(rows),
    )
