"""The footprint of what the vehicle flies, and whether guidance reaches the destination.

`vehicle_footprint` is the footprint guidance publishes and `reentry footprint`
draws: for a vehicle flown in α and σ the grid of constant trims of
`footprint.footprint` (lecture Fig. 22); for one steered in bank only (the
capsule) `footprint.bank_only_footprint`, its one α and |σ| with reversals.

Its `destination_inside` is true exactly when guidance's recommendation from the
same state reaches the destination within guidance's tolerance (`steer`, its
`reachable`): the picture, the console and the command say the same thing. The
recommendation comes with it (`Reach.steering`), so that a caller needs no second
search.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from guidance_node.footprint import Footprint, bank_only_footprint, footprint, has_lift
from guidance_node.predictor import Predictor
from guidance_node.results import Steering
from guidance_node.steering import auto_mode, steer

REACHABLE_TOL_M = 100.0  # guidance's tolerance: a landing this close is on the destination
GRID_BANKS = 13  # σ across ±the span on a vehicle flown in α and σ
# |σ| levels of a bank-only footprint, 0 to bank_max: 5° steps on the capsule, whose valid
# band at the start is 15° wide (load limit above, skip-out below)
BANK_ONLY_LEVELS = 37


@dataclass(frozen=True, kw_only=True)
class Reach:
    """A footprint and guidance's recommendation from the same state."""

    footprint: Footprint
    steering: Steering | None  # None without a destination or without lift


def vehicle_footprint(
    predictor: Predictor,
    state=None,
    destination: tuple[float, float] | None = None,
    n_alpha: int = 9,
    n_bank: int | None = None,
    bank_span_deg: float | None = None,
    tol_m: float = REACHABLE_TOL_M,
) -> Reach:
    """The footprint of what the vehicle flies from `state` (default the scenario's
    start), its `destination_inside` set from the recommendation (see the module doc).
    n_bank: σ values of the grid (default 13), or |σ| levels of a bank-only footprint
    (default BANK_ONLY_LEVELS: the steering's own scan)."""
    sc = predictor.scenario
    if destination is None and sc is not None:
        destination = sc.destination
    # a body without lift has one landing point whatever its bank: `footprint` says so
    bank_only = auto_mode(predictor.vehicle) == "bank_only" and has_lift(predictor.vehicle)
    if bank_only:
        n_bank = BANK_ONLY_LEVELS if n_bank is None else n_bank
        fp = bank_only_footprint(predictor, state, destination=destination, n_bank=n_bank)
    else:
        n_bank = GRID_BANKS if n_bank is None else n_bank
        fp = footprint(
            predictor,
            state,
            n_alpha=n_alpha,
            n_bank=n_bank,
            destination=destination,
            bank_span_deg=bank_span_deg,
        )
    if destination is None or not fp.has_lift:
        return Reach(footprint=fp, steering=None)
    s = steer(
        predictor,
        state,
        destination,
        footprint=None if bank_only else fp,
        tol_m=tol_m,
        n_alpha=n_alpha,
        n_bank=GRID_BANKS if bank_only else n_bank,
    )
    fp = dataclasses.replace(
        fp,
        destination_inside=s.reachable,
        trajectories=fp.trajectories + s.trajectories,
        compute_ms=fp.compute_ms + s.compute_ms,
    )
    return Reach(footprint=fp, steering=s)
