"""Figs. 20 and 22: the entry corridor, and the footprint of Wingrove & Coate.

Fig. 20: "for a vehicle returning from a Moon mission and using the purely ballistic
entry technique ... of the order of only 8 miles in width" (vacuum-perigee altitude
between the overshoot, skip-out, and the undershoot, 10 g, boundaries). Fig. 22: the
landing area reachable with constant trims, with its lines of constant α and σ, from
the etkin-glider-earth preset's start (`reentry footprint`).
"""

from __future__ import annotations

import numpy as np

from guidance_node.corridor import corridor, fly_angles
from guidance_node.picture import draw
from guidance_node.predictor import Predictor
from guidance_node.reach import vehicle_footprint
from reentry.figures.figure import Curve, Figure, Mark, Panel, between, curve_only
from simnode.physics.constants import MILE_M
from simnode.physics.layout import K_OUTCOME, K_PEAK_LOAD, OUT_SKIPPED_OUT
from simnode.scenario import load, parse

LUNAR_RETURN = """
[planet]
name = "earth"
atmosphere = "us1976"
rotating = false
[vehicle]
preset = "ballistic"
[entry]
speed_mps = 11000.0
fpa_deg = -6.0
"""
FIG20_ANGLES_DEG = tuple(np.round(np.arange(-5.5, -6.61, -0.02), 3))
FIG22_PRESET = "etkin-glider-earth"


def fig20() -> Figure:
    sc = parse(LUNAR_RETURN, "lunar-return-ballistic.toml")
    c = corridor(sc)
    K = fly_angles(sc, FIG20_ANGLES_DEG, 0.0, 0.0)
    peak = np.where(K[:, K_OUTCOME] == OUT_SKIPPED_OUT, np.nan, K[:, K_PEAK_LOAD])
    rows = (
        between(
            "corridor width, ballistic lunar return",
            "of the order of only 8 miles",
            c["width_perigee_m"] / MILE_M,
            "mi",
            5.0,
            12.0,
            reference=8.0,
            note="in vacuum-perigee altitude; 'of the order of': 5 to 12 miles",
        ),
        curve_only("overshoot boundary (skip-out)", "", c["overshoot_fpa_deg"], "°"),
        curve_only("undershoot boundary (10 g)", "", c["undershoot_fpa_deg"], "°"),
    )
    return Figure(
        "20",
        "The entry corridor",
        "A ballistic body returning from the Moon: 11,000 m/s at 400,000 ft, the US 1976 "
        "atmosphere, no rotation; the corridor lies between the skip-out and 10 g.",
        (
            Panel(
                "Peak deceleration against entry angle (skip-outs left out)",
                "entry angle (deg, negative below the horizon)",
                "peak deceleration (Earth g)",
                (Curve.of("ballistic, lunar return", FIG20_ANGLES_DEG, peak),),
                (
                    Mark("10 g, undershoot", y=10.0),
                    Mark("overshoot (skips out)", x=c["overshoot_fpa_deg"]),
                    Mark("undershoot", x=c["undershoot_fpa_deg"]),
                ),
                note=f"corridor {c['width_deg']:.2f}° wide: "
                f"{c['width_perigee_m'] / MILE_M:.1f} miles of vacuum perigee",
            ),
        ),
        rows,
    )


def fig22(image_path: str | None = None) -> Figure:
    """The footprint; drawn by guidance_node.picture into image_path when given."""
    sc = load(FIG22_PRESET)
    reach = vehicle_footprint(Predictor(sc), None, destination=sc.destination)
    fp, st = reach.footprint, reach.steering
    if image_path is not None:
        draw(fp, st, image_path, title=sc.name)
    miss = st.predicted_miss_m if st is not None else float("nan")
    rows = (
        between(
            "the recommended trim's miss of the destination",
            "where the vehicle will land",
            miss,
            "m",
            0.0,
            100.0,
            note="inside the footprint: the recommendation reaches it (guidance's 100 m)",
        ),
        curve_only(
            "lines of constant α",
            "labelled lines of constant angle of attack",
            len(fp.alphas_deg),
            "",
        ),
        curve_only(
            "lines of constant σ", "labelled lines of constant roll angle", len(fp.banks_deg), ""
        ),
    )
    return Figure(
        "22",
        "The footprint (Wingrove & Coate)",
        "The etkin-glider-earth preset's start: every constant trim (α, σ) flown to the "
        "end of entry; the reachable area, its lines, the destination and the "
        "recommended trim's landing.",
        (),
        rows,
        image=image_path,
    )
