"""The trim nearest to the one flown that lands within the limits: guidance's answer
when there is no destination to steer to.

Holding whatever trim the scenario starts with lets a vehicle skip out (lift up at an
angle inside its corridor), or break a limit, where another trim lands. Here the trim
flown is kept when it lands within the limits; else the trims of a scan over what the
vehicle can fly (|σ| from 0 to its bank limit with the sign flown, and on a vehicle
flown in α, α over its table) are flown from the state in one batch, the one nearest
to the trim flown among those that land within the limits is taken, and the segment
from the trim flown to it is flown at a few points (a second batch): the first of them
that lands within the limits is recommended.
"Nearest" weighs α and σ by the spans the vehicle allows, so that neither unit counts
for more. A trim that lands within the limits stays recommended, so the scan is flown
only when the trim flown stops being one.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from guidance_node.predictor import Prediction

# the scan: |σ| in this many steps from 0 to the bank limit, α in this many over the table
BANK_STEPS = 13
ALPHA_STEPS = 7
# then the segment from the trim flown to the scan's nearest, at this many points between,
# and this many bisections between the last point short of it and the first as good
SEGMENT_STEPS = 8
BISECTIONS = 3


@dataclasses.dataclass(frozen=True, kw_only=True)
class LandingTrim:
    """The recommended trim, its prediction (row `row` of `prediction`), whether it is
    the trim flown, and what the search flew."""

    alpha_deg: float
    bank_deg: float
    prediction: Prediction
    row: int
    valid: bool  # lands within the limits
    held: bool  # the trim flown
    flown: Prediction  # the trim flown's (one row)
    trajectories: int  # flown by the search, the trim flown's included
    compute_ms: float  # the search's predictions


def scan(vehicle, alpha_deg: float, bank_deg: float, flies_alpha: bool) -> np.ndarray:
    """(N, 2) trims (α, σ) of the scan: every α (flown in α) or the α flown, by every |σ|
    with the sign of the σ flown."""
    sign = -1.0 if bank_deg < 0.0 else 1.0
    banks = sign * np.linspace(0.0, vehicle.bank_max_deg, BANK_STEPS)
    alphas = (
        np.linspace(vehicle.alpha_min_deg, vehicle.alpha_max_deg, ALPHA_STEPS)
        if flies_alpha and vehicle.alpha_max_deg > vehicle.alpha_min_deg
        else np.array([alpha_deg])
    )
    return np.array([(float(a), float(b)) for a in alphas for b in banks])


def distance(vehicle, trims: np.ndarray, alpha_deg: float, bank_deg: float) -> np.ndarray:
    """How far each trim is from (α, σ): each axis over the span the vehicle allows."""
    a_span = max(vehicle.alpha_max_deg - vehicle.alpha_min_deg, 1e-9)
    b_span = max(vehicle.bank_max_deg, 1e-9)
    return np.hypot((trims[:, 0] - alpha_deg) / a_span, (trims[:, 1] - bank_deg) / b_span)


def landing_trim(predictor, state, alpha_deg: float, bank_deg: float, flies_alpha: bool):
    """The trim nearest to (α, σ), the trim flown, that lands within the limits from
    `state`: (α, σ) itself if it does. None of them lands within the limits: the one
    that lands (not a skip-out) nearest to it, flagged not valid; none lands at all: (α, σ)."""
    v = predictor.vehicle
    flew = []

    def predict(trims):
        q = predictor.predict(state, trims)
        flew.append(q)
        return q

    held = predict([(alpha_deg, bank_deg)])
    best = (held, 0)
    if not held.valid[0]:
        trims = scan(v, alpha_deg, bank_deg, flies_alpha)
        p = predict(trims)
        d = distance(v, trims, alpha_deg, bank_deg)
        for ok in (p.valid, p.landed & ~p.near_skip):
            if np.any(ok):
                k = int(np.flatnonzero(ok)[np.argmin(d[ok])])
                best = _nearer(predict, alpha_deg, bank_deg, p, k, ok is p.valid)
                break
    q, i = best
    row = q.row(i)
    return LandingTrim(
        alpha_deg=float(row["alpha_deg"]),
        bank_deg=float(row["bank_deg"]),
        prediction=q,
        row=i,
        valid=bool(row["valid"]),
        held=q is held,
        flown=held,
        trajectories=sum(len(f) for f in flew),
        compute_ms=sum(f.compute_ms for f in flew),
    )


def _nearer(predict, alpha_deg, bank_deg, p, k, want_valid):
    """(prediction, row) of the first trim along the segment from the trim flown to the
    scan's row k that is as good as row k (within the limits, or landing): the scan's
    steps are coarse."""
    a_k, b_k = float(p.row(k)["alpha_deg"]), float(p.row(k)["bank_deg"])

    def at(t):
        t = np.atleast_1d(t)
        return np.stack([alpha_deg + t * (a_k - alpha_deg), bank_deg + t * (b_k - bank_deg)], 1)

    def good(q):
        return q.valid if want_valid else q.landed & ~q.near_skip

    ts = np.arange(1, SEGMENT_STEPS) / SEGMENT_STEPS
    q = predict(at(ts))
    ok = good(q)
    best, i = (p, k), 1.0
    if np.any(ok):
        j = int(np.flatnonzero(ok)[0])
        best, i = (q, j), float(ts[j])
    lo, hi = i - 1.0 / SEGMENT_STEPS, i
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        q = predict(at(mid))
        if good(q)[0]:
            best, hi = (q, 0), mid
        else:
            lo = mid
    return best
