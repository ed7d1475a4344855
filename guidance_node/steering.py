"""Steering: the constant trim (α, σ) whose predicted landing point is the destination.

Two constant-trim modes (`mode="auto"` picks by vehicle):

- "alpha_bank" (the glider, any vehicle flown in α and σ): start from the
  footprint grid — the grid triangles whose landing points enclose the
  destination give a start by barycentric (piecewise-linear) inversion, else
  the nearest valid trim — then Newton on the predictor: the residual is the
  landing point minus the destination in along-track / cross-track metres of
  the vehicle's current ground track; the 2 × 2 Jacobian by finite
  differences, the base trim and its two perturbations flown in one batch.
  Steps are limited (10° in α, 20° in σ), clamped to the vehicle's range and
  damped Levenberg-Marquardt style when a step lands farther or on an
  invalid trim (skip-out, load or heat limit).
- "bank_only" (the capsule: it flies at its trim α and steers with the lift
  vector): α held at the current trim, σ found by a 1-D search on the
  along-track error — a scan of |σ| over [0, bank_max] for both signs in one
  batch, a bracket of valid trims, then regula falsi (Illinois), both signs
  in one batch per iteration — and the sign of σ chosen for the cross-track by
  the lateral logic (`_lateral`): the current sign is kept until the other
  sign's range-matching trim would land within a deadband (that narrows with
  the range to go) of the destination, or past it, then reversed
  (Apollo-style lateral logic on the constant-trim display; wings level: the
  nearer landing). The answer is one constant trim of the display, flown with
  the reversals to come: when the destination lies across the track between the
  two signs' range-matching landings, the reversals reach it (`_with_reversals`),
  and the prediction is the point between them across from the destination;
  beyond either, it is out of reach (sideways) and the prediction is the sign's
  own landing.

Out of reach: the nearest reachable point (the best valid trim's landing),
`reachable = False` and the reason:
  too_short  the destination is short of every valid landing (Fig. 21: the
             short-range edge is the load / heating limit),
  too_long   beyond every valid landing (the long-range edge: max L/D, skip-out),
  sideways   within the along-track span but beyond the maximum manoeuvre
             boundary (bank_only: beyond both signs' constant-bank landings),
  limits     landing there is possible only by breaking the load or heat limit.
`reachable` is `predicted_miss_m <= tol_m`.

A third mode, "predictor_corrector" (never picked by "auto"): the numerical
predictor-corrector of `guidance_node.fnpeg` — α at the current trim, a bank
profile linear in speed corrected to zero along-track range-to-go every
call, bank reversals from a predicted cross-track corridor, σ reduced when
the predicted load or heat rate is over its limit; `bank_deg` is the profile
at the current speed. `start` (the last answer) warm-starts its bracket.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from guidance_node.fnpeg import steer_predictor_corrector
from guidance_node.footprint import (
    TrackFrame,
    _limited_by,
    _tri_contains,
    held_alpha,
    nearest_on_polygon,
)
from guidance_node.footprint import footprint as make_footprint
from guidance_node.predictor import Predictor, _get, current_trim, initial_state
from guidance_node.results import Steering, SteeringMemory
from simnode.physics.frames import great_circle_m
from simnode.physics.samebits import Singular, dot, lstsq_rank1, solve2

MAX_D_ALPHA_DEG = 10.0
MAX_D_BANK_DEG = 20.0
# Bank only, out of reach along the track: the answer backs off the last valid |σ| by this
# toward the valid side. That edge borders a skip-out (long) or a limit (short), which the
# predictor's 2 s step does not place to the degree: on the edge itself a generated capsule
# whose destination lay beyond its long-range edge skipped out (scenariogen seed 130);
# 5° inside, it lands 111 km from the destination.
EDGE_MARGIN_BANK_DEG = 5.0
H_ALPHA_DEG = 0.05  # finite-difference steps
H_BANK_DEG = 0.1


def auto_mode(vehicle) -> str:
    """The vehicle's own steering: bank_only for one flown at its trim α (a capsule,
    a fixed-α vehicle), alpha_bank for one that flies α too (`Vehicle.steering_mode`)."""
    return vehicle.steering_mode


class _Eval:
    """Predictor calls with the residual in track coordinates."""

    def __init__(self, predictor: Predictor, state, slew, dest, frame: TrackFrame):
        self.pr, self.state, self.slew, self.frame = predictor, state, slew, frame
        self.dest = dest
        self.aim(dest)
        self.n = 0
        self.batches = 0

    def aim(self, target):
        """Residuals from now on relative to `target` (lat, lon)."""
        self.da, self.dc = (float(v) for v in self.frame.coords(target[0], target[1]))

    def __call__(self, trims):
        p = self.pr.predict(self.state, trims, slew=self.slew)
        self.n += len(p)
        self.batches += 1
        a, c = self.frame.coords(p.lat_deg, p.lon_deg)
        return p, np.stack([a - self.da, c - self.dc], axis=-1)


def _result(
    mode,
    ev: _Eval,
    p,
    i,
    res,
    reachable_tol,
    t0,
    iterations,
    converged,
    reason=None,
    detail="",
    nearest=None,
) -> Steering:
    """Steering from row i of prediction p; res its (along, cross) residual."""
    R = ev.pr.model.planet.radius_m
    miss = float(great_circle_m(p.lat_deg[i], p.lon_deg[i], ev.dest[0], ev.dest[1], R))
    reachable = bool(p.valid[i]) and miss <= reachable_tol
    return Steering(
        mode=mode,
        alpha_deg=float(p.alpha_deg[i]),
        bank_deg=float(p.bank_deg[i]),
        predicted_lat_deg=float(p.lat_deg[i]),
        predicted_lon_deg=float(p.lon_deg[i]),
        predicted_miss_m=miss,
        along_track_miss_m=float(res[0]),
        cross_track_miss_m=float(res[1]),
        peak_load_g=float(p.peak_load_g[i]),
        peak_heat_rate_wpm2=float(p.peak_heat_rate_wpm2[i]),
        outcome=p.outcome_name(i),
        near_skip=bool(p.near_skip[i]),
        time_to_go_s=float(p.time_to_go_s[i]),
        reachable=reachable,
        converged=bool(converged),
        reason=None if reachable else reason,
        detail="" if reachable else detail,
        nearest_reachable=None if reachable else nearest,
        destination=tuple(ev.dest),
        iterations=iterations,
        trajectories=ev.n,
        residual_m=(float(res[0]), float(res[1])),
        density_factor=p.density_factor,
        compute_ms=(time.perf_counter() - t0) * 1e3,
    )


# --------------------------------------------------------------------------- α and σ


def _newton(ev: _Eval, p0, vehicle, tol_m, max_iter):
    """Damped Newton from trim p0. Returns (prediction, residuals, iterations, converged,
    trim) of the best valid point met (its row 0 is the trim, rows 1-2 the perturbations)."""
    amin, amax, bmax = vehicle.alpha_min_deg, vehicle.alpha_max_deg, vehicle.bank_max_deg

    def batch(p):
        ha = H_ALPHA_DEG if p[0] + H_ALPHA_DEG <= amax else -H_ALPHA_DEG
        hb = H_BANK_DEG if p[1] + H_BANK_DEG <= bmax else -H_BANK_DEG
        pr, r = ev([p, (p[0] + ha, p[1]), (p[0], p[1] + hb)])
        J = np.stack([(r[1] - r[0]) / ha, (r[2] - r[0]) / hb], axis=1)
        return pr, r, J

    p = np.array([min(max(p0[0], amin), amax), min(max(p0[1], -bmax), bmax)])
    pr, r, J = batch(p)
    best = (pr, r, p.copy())
    f = float(np.hypot(*r[0])) if pr.valid[0] else math.inf
    lam = 0.0
    it = 0
    converged = False
    while it < max_iter:
        if pr.valid[0] and f <= tol_m:
            converged = True
            break
        it += 1
        c0, c1 = J[:, 0], J[:, 1]
        JtJ = np.array([[dot(c0, c0), dot(c0, c1)], [dot(c1, c0), dot(c1, c1)]])
        g = np.array([dot(c0, r[0]), dot(c1, r[0])])
        try:
            d = -solve2(JtJ + lam * np.diag(np.diag(JtJ) + 1e-12), g)
        except Singular:
            d = -lstsq_rank1(J, r[0])
        s = max(abs(d[0]) / MAX_D_ALPHA_DEG, abs(d[1]) / MAX_D_BANK_DEG, 1.0)
        d = d / s
        pn = np.array([min(max(p[0] + d[0], amin), amax), min(max(p[1] + d[1], -bmax), bmax)])
        if np.max(np.abs(pn - p)) < 1e-6:
            break  # pinned at a bound or a limit
        prn, rn, Jn = batch(pn)
        fn = float(np.hypot(*rn[0])) if prn.valid[0] else math.inf
        if fn < f or not math.isfinite(f):
            p, pr, r, J, f = pn, prn, rn, Jn, fn
            if math.isfinite(fn):
                best = (pr, r, p.copy())
            lam = 0.0 if lam < 1e-3 else lam / 10.0
        else:
            lam = 1e-2 if lam == 0.0 else lam * 10.0
            if lam > 1e6:
                break
    return best[0], best[1], it, converged and best[0].valid[0], best[2]


def _starts(fp, dest, n=3):
    """Start trims: barycentric inversion in the grid triangles that hold the destination,
    then the nearest valid grid trims."""
    out = []
    d = fp.plane.to(dest[0], dest[1])
    if len(fp.cells):
        hit = np.flatnonzero(_tri_contains(fp.cells, d))
        for k in hit:
            t, tr = fp.cells[k], fp.cell_trims[k]
            M = np.array(
                [[t[0, 0] - t[2, 0], t[1, 0] - t[2, 0]], [t[0, 1] - t[2, 1], t[1, 1] - t[2, 1]]]
            )
            try:
                w01 = solve2(M, d - t[2])
            except Singular:
                continue
            w = np.array([w01[0], w01[1], 1.0 - w01.sum()])
            out.append((float(dot(w, tr[:, 0])), float(dot(w, tr[:, 1]))))
    g = fp.grid
    idx = np.flatnonzero(g.valid)
    if len(idx):
        uv = fp.plane.to(g.lat_deg[idx], g.lon_deg[idx])
        order = idx[np.argsort(np.hypot(*(uv - d).T))]
        out += [(float(g.alpha_deg[k]), float(g.bank_deg[k])) for k in order[:n]]
    uniq = []
    for s in out:
        if all(abs(s[0] - u[0]) > 0.5 or abs(s[1] - u[1]) > 1.0 for u in uniq):
            uniq.append(s)
    return uniq[:n]


def _why_2d(fp, dest, frame: TrackFrame):
    """(reason, detail) for a destination out of reach of the grid's valid trims."""
    g = fp.grid
    na, nb = fp.shape
    uv = fp.plane.to(g.lat_deg, g.lon_deg).reshape(na, nb, 2)
    landed = g.landed.reshape(na, nb)
    tris = []
    for i in range(na - 1):
        for j in range(nb - 1):
            c = [(i, j), (i, j + 1), (i + 1, j + 1), (i + 1, j)]
            if all(landed[q] for q in c):
                tris += [[uv[c[0]], uv[c[1]], uv[c[2]]], [uv[c[0]], uv[c[2]], uv[c[3]]]]
    d = fp.plane.to(dest[0], dest[1])
    idx = np.flatnonzero(g.valid)
    if tris and _tri_contains(np.array(tris), d).any():
        lim = []
        if g.over_load.any():
            lim.append(f"load > {g.load_limit_g:g} g")
        if g.over_heat.any():
            lim.append(f"heat rate > {g.heat_limit_wpm2:g} W/m²")
        return "limits", "only trims over a limit land there (" + ", ".join(lim) + ")"
    if not len(idx):
        return "limits", "no trim of the grid lands within the limits"
    along, cross = frame.coords(g.lat_deg[idx], g.lon_deg[idx])
    da, dc = frame.coords(dest[0], dest[1])
    k = idx[np.argmin(np.hypot(along - da, cross - dc))]
    i, j = divmod(int(k), nb)
    bounded = ", ".join(_limited_by(g, (na, nb), i, j)) or "the grid"
    if da < along.min():
        return "too_short", (
            f"{(along.min() - da) / 1000:.0f} km short of the shortest valid "
            f"landing (short-range edge: load / heating limit; nearest trim "
            f"bounded by {bounded})"
        )
    if da > along.max():
        return "too_long", (
            f"{(da - along.max()) / 1000:.0f} km beyond the longest valid "
            f"landing (long-range edge: max L/D, skip-out; nearest trim bounded "
            f"by {bounded})"
        )
    return "sideways", (
        f"beyond the maximum manoeuvre boundary ({dc / 1000:+.0f} km across the "
        f"track; nearest trim bounded by {bounded})"
    )


def _descend(ev, fp, target, vehicle, tol_m, max_iter, n_starts):
    """Newton toward `target` from up to n_starts grid starts. Returns ((miss to target,
    prediction, converged) of the best valid end or None, iterations)."""
    ev.aim(target)
    best, iters = None, 0
    for s in _starts(fp, target, n_starts):
        pr, r, it, conv, p = _newton(ev, s, vehicle, tol_m, max_iter)
        iters += it
        f = float(np.hypot(*r[0])) if pr.valid[0] else math.inf
        if math.isfinite(f) and (best is None or f < best[0]):
            best = (f, pr, conv)
        if conv:
            break
    return best, iters


def _steer_2d(ev, fp, vehicle, tol_m, max_iter, t0):
    dest = ev.dest
    R = ev.pr.model.planet.radius_m
    # inside: from the triangles that hold it; outside: one descent from the nearest valid
    # trim straight at it (it may end past the outline, which is drawn at grid resolution)
    best, iters = _descend(
        ev, fp, dest, vehicle, tol_m, max_iter, 3 if fp.destination_inside else 1
    )
    if best is None or not best[2]:
        # out of reach (or Newton failed): aim at the nearest point of the reachable
        # area's outline, from the valid trims nearest to it
        ring = np.array(fp.boundary, float) if fp.boundary else None
        if ring is not None and len(ring) >= 3:
            uv = fp.plane.to(ring[:, 0], ring[:, 1])
            q = nearest_on_polygon(fp.plane.to(dest[0], dest[1]), uv)
            qlat, qlon = fp.plane.back(q)
            b2, it2 = _descend(ev, fp, (float(qlat), float(qlon)), vehicle, tol_m, max_iter, 1)
            iters += it2
            if b2 is not None:
                m2 = great_circle_m(b2[1].lat_deg[0], b2[1].lon_deg[0], dest[0], dest[1], R)
                m1 = (
                    great_circle_m(best[1].lat_deg[0], best[1].lon_deg[0], dest[0], dest[1], R)
                    if best is not None
                    else math.inf
                )
                if m2 < m1:
                    best = (m2, b2[1], False)
    ev.aim(dest)
    if best is None:
        g = fp.grid
        k = int(np.argmax(g.valid)) if g.valid.any() else 0
        pr, r = ev([(g.alpha_deg[k], g.bank_deg[k])])
        best = (math.inf, pr, False)
    _, pr, conv = best
    a, c = ev.frame.coords(pr.lat_deg[:1], pr.lon_deg[:1])
    res = (float(a[0] - ev.da), float(c[0] - ev.dc))
    reason, detail, nearest = None, "", None
    miss = float(great_circle_m(pr.lat_deg[0], pr.lon_deg[0], dest[0], dest[1], R))
    if not (pr.valid[0] and miss <= tol_m):
        reason, detail = _why_2d(fp, dest, ev.frame)
        if fp.destination_inside and reason == "sideways":
            detail = "inside the grid's footprint, but Newton did not converge: " + detail
        nearest = (float(pr.lat_deg[0]), float(pr.lon_deg[0])) if pr.valid[0] else None
    return _result(
        "alpha_bank", ev, pr, 0, res, tol_m, t0, iters, bool(conv), reason, detail, nearest
    )


# --------------------------------------------------------------------------- σ only


# The bank-only lateral logic: Apollo-style lateral logic (a cross-range corridor that
# narrows toward the target) applied to the constant-trim display of Wingrove & Coate
# (lecture Fig. 22). The display shows, for each sign of σ, where the constant |σ| that
# matches the range lands. Flying one sign moves both landings toward that side, so the
# pilot keeps the sign until the OTHER sign's landing has come to within the deadband
# of the destination (or past it), then reverses: flown to the end from there, it lands
# on the destination. Each reversal leaves the landing within the corridor's half-width
# on the other side, and the corridor narrows with range to go, so the reversals
# converge (2-4 a run). Two simpler rules fail: the nearer sign every
# cycle (5-12 reversals, 2-16 km across the track), and reversing when the current
# sign's landing is past the destination by the deadband, which is true of both signs
# whenever the destination lies between them (a destination near the track: a reversal
# every cycle, 40-50 a run, misses of 100 km and the load limit broken).
LATERAL_DEADBAND_MIN_M = 300.0  # the corridor's half-width at the target
LATERAL_DEADBAND_PER_M = 0.01  # ... plus this × the along-track range to go
LATERAL_REVERSE_AT = 1.5  # reverse when the other sign's landing is within
# this × the deadband of the destination: a lead,
# as the reversal itself (the bank swung through lift
# up at the rate limit) carries the landing on toward
# the old turn. Capsule Monte Carlo p95, destination
# on the track: lead 0 12.8 km, 1 4.9 km, 2 1.9 km
# (no trend); 1.5 with the trend 1.8 km
LATERAL_LOCK_SPEED_MPS = 1500.0  # below this the sign is held: a reversal then costs
# more range and heading than it buys back


def deadband_m(range_to_go_m: float) -> float:
    """The cross-track deadband (m) at this along-track range to go."""
    return LATERAL_DEADBAND_MIN_M + LATERAL_DEADBAND_PER_M * max(float(range_to_go_m), 0.0)


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Candidate:
    """One constant bank the bank-only search found: where it lands against the
    destination."""

    miss_m: float  # the residual's length, along and across
    prediction: object  # the Prediction it is a row of
    row: int
    residual_m: np.ndarray  # (1, 2): along, cross
    converged: bool  # the along-track residual within tolerance
    sign: int  # of σ

    @property
    def along_m(self) -> float:
        return float(self.residual_m[0, 0])

    @property
    def cross_m(self) -> float:
        return float(self.residual_m[0, 1])


def _reached_m(per_sign: dict, current_sign: int) -> float:
    """Where the other sign's range-matching landing lies across the track, signed so
    that > 0 is past the destination toward the current sign's turn."""
    return current_sign * per_sign[-current_sign].cross_m


def _lateral(
    per_sign: dict,
    current_sign: int,
    range_to_go_m: float,
    speed_mps: float,
    last_reached_m: float | None = None,
) -> _Candidate:
    """The candidate to fly, from each sign's range-matching constant bank: the current
    sign's, unless the other sign's landing has come to within the deadband of the
    destination, or past it, on the side the current sign turns toward (then the
    other's). With no current sign (wings level) or no range solution for one sign: the
    nearer landing, or the only one.

    last_reached_m: the last cycle's `reached` (below) under the same sign, if any. Near
    the peak load the other sign's landing sweeps across the track by tens of km a
    cycle; the reversal is then called at the cycle nearest the extrapolated crossing
    (on the landing extrapolated half a cycle on), not up to a cycle late."""
    if current_sign not in per_sign or len(per_sign) == 1:
        if current_sign in per_sign:
            return per_sign[current_sign]
        return min(per_sign.values(), key=lambda c: c.miss_m)
    other = per_sign[-current_sign]
    reached = _reached_m(per_sign, current_sign)
    if last_reached_m is not None:
        # the crossing, extrapolated, falls nearer this cycle than the next: act now
        reached += 0.5 * max(reached - last_reached_m, 0.0)
    if (
        reached > -LATERAL_REVERSE_AT * deadband_m(range_to_go_m)
        and speed_mps > LATERAL_LOCK_SPEED_MPS
    ):
        return other
    return per_sign[current_sign]


@dataclasses.dataclass(frozen=True, kw_only=True)
class _BankScan:
    """Constant banks at one α, both signs, flown from the state."""

    mags: np.ndarray  # |σ| of the scan, from 0
    trims: list  # (α, σ): 0 first, then +|σ|, then −|σ|
    prediction: object
    residual_m: np.ndarray  # (n, 2) along, cross per trim
    sides: dict  # sign → the scan's rows of that sign, from σ = 0


def _bank_scan(ev, alpha, bmax, n_scan) -> _BankScan:
    mags = np.linspace(0.0, bmax, n_scan) if bmax > 0 else np.array([0.0])
    trims = [(alpha, 0.0)] + [(alpha, m) for m in mags[1:]] + [(alpha, -m) for m in mags[1:]]
    pr, r = ev(trims)
    m1 = len(mags) - 1
    sides = {+1: [0] + list(range(1, 1 + m1)), -1: [0] + list(range(1 + m1, 1 + 2 * m1))}
    return _BankScan(mags=mags, trims=trims, prediction=pr, residual_m=r, sides=sides)


def _range_brackets(scan: _BankScan) -> dict:
    """Per sign, the two neighbouring valid banks whose landings straddle the destination
    along the track, the pair nearest it across the track: sign → (key, |σ|0, along0,
    |σ|1, along1)."""
    pr, r = scan.prediction, scan.residual_m
    brackets = {}
    for sgn, rows in scan.sides.items():
        for a, b in zip(rows, rows[1:]):
            if pr.valid[a] and pr.valid[b] and r[a, 0] * r[b, 0] <= 0.0:
                key = min(abs(r[a, 1]), abs(r[b, 1]))
                if sgn not in brackets or key < brackets[sgn][0]:
                    brackets[sgn] = (
                        key,
                        scan.mags[rows.index(a)],
                        r[a, 0],
                        scan.mags[rows.index(b)],
                        r[b, 0],
                    )
    return brackets


def _solve_brackets(ev, alpha, brackets, tol_along, max_iter):
    """Illinois regula falsi on |σ| inside each bracket, both signs in one batch per
    iteration: sign → (prediction, row, residual) of its last iterate, and the
    iterations."""
    state = {s: list(v[1:]) + [0] for s, v in brackets.items()}  # m0, f0, m1, f1, side
    last = {}
    iters = 0
    for _ in range(max_iter):
        live = [s for s in list(state) if s not in last or abs(last[s][2][0, 0]) > tol_along]
        live = [s for s in live if abs(state[s][2] - state[s][0]) > 1e-7]
        if not live:
            break
        iters += 1
        ms = []
        for s in live:
            m0, f0, m1_, f1, _ = state[s]
            m = m1_ - f1 * (m1_ - m0) / (f1 - f0) if f1 != f0 else 0.5 * (m0 + m1_)
            if not (min(m0, m1_) < m < max(m0, m1_)):
                m = 0.5 * (m0 + m1_)
            ms.append(m)
        p2, r2 = ev([(alpha, s * m) for s, m in zip(live, ms)])
        for k, (s, m) in enumerate(zip(live, ms)):
            if not p2.valid[k]:  # an invalid hole inside the bracket: give this side up
                del state[s]
                continue
            last[s] = (p2, k, r2[k : k + 1])
            m0, f0, m1_, f1, side = state[s]
            f = r2[k, 0]
            if f * f1 > 0:
                state[s] = [m0, f0 * (0.5 if side == -1 else 1.0), m, f, -1]
            else:
                state[s] = [m1_, f1, m, f, 1]  # m1 retained for the first time
    return last, iters


def _candidates(scan: _BankScan, brackets, last, alpha, tol_along) -> list[_Candidate]:
    """The solved banks, then the brackets' own ends (should a search have failed)."""

    def cand(p, k, rr, s):
        return _Candidate(
            miss_m=float(np.hypot(*rr[0])),
            prediction=p,
            row=k,
            residual_m=rr,
            converged=bool(abs(rr[0, 0]) <= tol_along),
            sign=s,
        )

    out = [cand(p2, k, rr, s) for s, (p2, k, rr) in last.items()]
    r = scan.residual_m
    for s, br in brackets.items():
        for m in (br[1], br[3]):
            k = scan.trims.index((alpha, s * m)) if m > 0 else 0
            out.append(cand(scan.prediction, k, r[k : k + 1], s))
    return out


def _best_per_sign(cands: list[_Candidate]) -> dict:
    """Each sign's constant |σ| that best matches the range (converged first)."""
    per_sign = {}
    for c in cands:
        if c.sign not in per_sign or (not c.converged, abs(c.along_m)) < (
            not per_sign[c.sign].converged,
            abs(per_sign[c.sign].along_m),
        ):
            per_sign[c.sign] = c
    return per_sign


def _out_of_reach(pr, r) -> tuple[str, str]:
    """Why no constant bank at this α matches the range: (reason, detail)."""
    valid = np.flatnonzero(pr.valid)
    landed = np.flatnonzero(pr.landed)
    if (
        len(landed)
        and np.any(r[landed, 0] > 0)
        and np.any(r[landed, 0] < 0)
        and (not len(valid) or np.all(r[valid, 0] > 0) or np.all(r[valid, 0] < 0))
    ):
        return "limits", "only banks over the load / heat limit land at this range"
    if len(valid) and np.all(r[valid, 0] > 0):
        return "too_short", (
            "every valid bank lands beyond the destination (the "
            "short-range edge: load / heating limit)"
        )
    if len(valid):
        return "too_long", (
            "every valid bank lands short of the destination (the "
            "long-range edge: max L/D, skip-out)"
        )
    return "limits", "no bank at this α lands within the limits"


def _with_reversals(s: Steering, per_sign: dict, ev: _Eval, tol_m: float) -> Steering:
    """The bank-only answer `s` as flown with the lateral logic's reversals: when the
    destination lies across the track between the two signs' range-matching landings,
    the recommendation reaches it. A reversal at time t moves the landing continuously
    from one sign's landing (t at the start) to the other's (t at the end), each sign's
    |σ| re-solved for the range every cycle; so every point of the segment between them
    is reached by some reversal. The prediction is the point of that segment across
    from the destination (its along-track residual interpolated; the cross-track one
    zero); the peak load and heat rate the larger of the two sides'. Out of that
    segment `s` stays as it is: sideways."""
    if len(per_sign) < 2:
        return s
    plus, minus = per_sign[+1], per_sign[-1]
    if plus.cross_m * minus.cross_m > 0.0:
        return s
    t = minus.cross_m / (minus.cross_m - plus.cross_m) if plus.cross_m != minus.cross_m else 0.5
    along = minus.along_m + t * (plus.along_m - minus.along_m)
    lat, lon = ev.frame.point(ev.da + along, ev.dc)
    R = ev.pr.model.planet.radius_m
    miss = float(great_circle_m(float(lat), float(lon), ev.dest[0], ev.dest[1], R))
    reachable = miss <= tol_m

    def side(c, name):
        return float(getattr(c.prediction, name)[c.row])

    other = per_sign[-1 if s.bank_deg >= 0 else +1]
    return dataclasses.replace(
        s,
        predicted_lat_deg=float(lat),
        predicted_lon_deg=float(lon),
        predicted_miss_m=miss,
        along_track_miss_m=float(along),
        cross_track_miss_m=0.0,
        peak_load_g=max(s.peak_load_g, side(other, "peak_load_g")),
        peak_heat_rate_wpm2=max(s.peak_heat_rate_wpm2, side(other, "peak_heat_rate_wpm2")),
        reachable=reachable,
        reason=None if reachable else "too_short" if along > 0 else "too_long",
        detail=(
            f"with bank reversals, between the constant bank of sign +1 (lands "
            f"{plus.cross_m / 1000:+.1f} km across) and of sign -1 ({minus.cross_m / 1000:+.1f}"
            f" km)"
        ),
        nearest_reachable=None if reachable else (float(lat), float(lon)),
    )


def _toward_the_edge(ev, alpha, scan: _BankScan, bmax):
    """The valid bank nearest the destination, refined toward its invalid neighbour
    (bisection on validity), then backed off the edge by EDGE_MARGIN_BANK_DEG:
    ((prediction, row, residual), iterations)."""
    pr, r, mags = scan.prediction, scan.residual_m, scan.mags
    valid = np.flatnonzero(pr.valid)
    k = valid[np.argmin(np.hypot(r[valid, 0], r[valid, 1]))]
    sgn = 1 if k in scan.sides[1] else -1
    rows = scan.sides[sgn]
    pos = rows.index(k)
    nb_rows = [rows[q] for q in (pos - 1, pos + 1) if 0 <= q < len(rows) and not pr.valid[rows[q]]]
    best = (pr, k, r[k : k + 1])
    iters = 0
    if nb_rows:
        m_ok, m_bad = mags[pos], mags[rows.index(nb_rows[0])]
        for _ in range(8):
            iters += 1
            m = 0.5 * (m_ok + m_bad)
            p2, r2 = ev([(alpha, sgn * m)])
            if p2.valid[0]:
                m_ok = m
                if np.hypot(*r2[0]) < np.hypot(*best[2][0]):
                    best = (p2, 0, r2)
            else:
                m_bad = m
        m_safe = min(max(m_ok + math.copysign(EDGE_MARGIN_BANK_DEG, m_ok - m_bad), 0.0), bmax)
        iters += 1
        p2, r2 = ev([(alpha, sgn * m_safe)])
        if p2.valid[0]:
            best = (p2, 0, r2)
    return best, iters


def _steer_bank(
    ev,
    alpha,
    vehicle,
    tol_m,
    max_iter,
    n_scan,
    t0,
    current_sign,
    speed_mps,
    memory: SteeringMemory,
):
    """Bank only at α: the constant |σ| of each sign that matches the range, and the sign
    the lateral logic picks; out of reach along the track, the valid bank nearest the
    destination, off the edge. current_sign: of the σ flown (0: wings level); memory:
    the flight's (`steer` makes one when it is given none)."""
    bmax = vehicle.bank_max_deg
    scan = _bank_scan(ev, alpha, bmax, n_scan)
    tol_along = 0.25 * tol_m
    brackets = _range_brackets(scan)
    last, iters = _solve_brackets(ev, alpha, brackets, tol_along, max_iter)
    cands = _candidates(scan, brackets, last, alpha, tol_along)
    if cands:
        per_sign = _best_per_sign(cands)
        # the other sign's landing last cycle (the flight's memory), for the same
        # destination and sign
        key = (current_sign, tuple(ev.dest))
        memo = memory.lateral
        reached_last = memo[1] if memo is not None and memo[0] == key else None
        c = _lateral(per_sign, current_sign, ev.da, speed_mps, reached_last)
        memory.lateral = None
        if current_sign in per_sign and -current_sign in per_sign:
            memory.lateral = (key, _reached_m(per_sign, current_sign))
        p2, k = c.prediction, c.row
        R = ev.pr.model.planet.radius_m
        miss = float(great_circle_m(p2.lat_deg[k], p2.lon_deg[k], ev.dest[0], ev.dest[1], R))
        reason = detail = None
        if miss > tol_m:
            reason = "sideways"
            detail = (
                f"along-track matched; the constant bank of sign {c.sign:+d} (lateral "
                f"deadband {deadband_m(ev.da) / 1000:.1f} km) lands "
                f"{c.cross_m / 1000:+.1f} km across the track from the destination, "
                f"beyond the other sign's landing: no reversal brings it back"
            )
        s = _result(
            "bank_only",
            ev,
            p2,
            k,
            c.residual_m[0],
            tol_m,
            t0,
            iters,
            c.converged,
            reason,
            detail,
            (float(p2.lat_deg[k]), float(p2.lon_deg[k])),
        )
        return _with_reversals(s, per_sign, ev, tol_m) if miss > tol_m else s
    # no valid bracket: out of reach along the track
    pr, r = scan.prediction, scan.residual_m
    reason, detail = _out_of_reach(pr, r)
    if not pr.valid.any():
        return _result("bank_only", ev, pr, 0, r[0], tol_m, t0, iters, False, reason, detail, None)
    (p2, k2, rr), more = _toward_the_edge(ev, alpha, scan, bmax)
    return _result(
        "bank_only",
        ev,
        p2,
        k2,
        rr[0],
        tol_m,
        t0,
        iters + more,
        False,
        reason,
        detail,
        (float(p2.lat_deg[k2]), float(p2.lon_deg[k2])),
    )


# --------------------------------------------------------------------------- entry point


def _steer_alpha_bank(ev, state, start, footprint, grid, slew, v, tol_m, max_iter, t0):
    """α and σ: Newton from the last cycle's answer when there is one, else (or when
    that does not converge) from the footprint's grid."""
    iters = 0
    if start is not None:
        # warm start (the last cycle's answer): Newton from it, the grid only if that fails
        pr, r, iters, conv, p = _newton(ev, start, v, tol_m, max_iter)
        if conv:
            return _result("alpha_bank", ev, pr, 0, r[0], tol_m, t0, iters, True)
    if footprint is None:
        footprint = make_footprint(ev.pr, state, *grid, tuple(ev.dest), slew=slew)
        ev.n += footprint.trajectories
    out = _steer_2d(ev, footprint, v, tol_m, max_iter, t0)
    return dataclasses.replace(out, iterations=out.iterations + iters)


def steer(
    predictor: Predictor,
    state=None,
    destination: tuple[float, float] | None = None,
    footprint=None,
    tol_m: float = 100.0,
    max_iter: int = 15,
    mode: str = "auto",
    slew: bool | None = None,
    n_scan: int = 37,
    fixed_alpha_deg: float | None = None,
    n_alpha: int = 9,
    n_bank: int = 13,
    start: tuple[float, float] | None = None,
    pc_options: dict | None = None,
    memory: SteeringMemory | None = None,
) -> Steering:
    """The recommended constant trim to the destination from `state` (default the
    scenario's start, trims at rest there; see `Predictor` for slew).

    footprint: a `Footprint` of this state to start from (alpha_bank); computed
    if not given (its trajectories then count in `trajectories`).
    fixed_alpha_deg: the α of bank_only and predictor_corrector (default `footprint.held_alpha`).
    start: a trim to try Newton from first (alpha_bank; the last guidance cycle's
    answer): the footprint is flown only if that does not converge.
    pc_options: keyword arguments for `fnpeg.steer_predictor_corrector` (e.g.
    limit_feedback=False).
    memory: the flight's `SteeringMemory`, the same object every cycle (bank only: the
    lateral logic's last reach; predictor-corrector: its warm starts); none: a new one.
    """
    t0 = time.perf_counter()
    memory = SteeringMemory() if memory is None else memory
    sc = predictor.scenario
    if state is None:
        state = initial_state(sc)
        if slew is None:
            slew = False
    if destination is None:
        destination = sc.destination if sc is not None else None
    if destination is None:
        raise ValueError("steer: no destination")
    v = predictor.vehicle
    if mode == "auto":
        mode = auto_mode(v)
    if mode not in ("alpha_bank", "bank_only", "predictor_corrector"):
        raise ValueError(
            f"steer: mode {mode!r}: alpha_bank, bank_only, predictor_corrector or auto"
        )
    frame = TrackFrame.of_state(state, predictor.model.planet.radius_m)
    if mode == "predictor_corrector":
        alpha = held_alpha(predictor, state, fixed_alpha_deg)
        alpha = min(max(alpha, v.alpha_min_deg), v.alpha_max_deg)
        # α joins the corrector on a vehicle flown in α, about the α it was meant to fly
        # (the scenario's trim; else the first cycle's)
        alpha_ref = None
        if fixed_alpha_deg is None and auto_mode(v) == "alpha_bank":
            alpha_ref = memory.pc_alpha_ref_deg
            if alpha_ref is None:
                alpha_ref = sc.alpha_deg if sc is not None else alpha
                memory.pc_alpha_ref_deg = alpha_ref
        return steer_predictor_corrector(
            predictor,
            state,
            destination,
            frame,
            alpha,
            tol_m,
            max_iter,
            slew,
            start,
            t0,
            alpha_ref=alpha_ref,
            memory=memory,
            **(pc_options or {}),
        )
    ev = _Eval(predictor, state, slew, tuple(destination), frame)
    if mode == "bank_only":
        alpha = held_alpha(predictor, state, fixed_alpha_deg)
        alpha = min(max(alpha, v.alpha_min_deg), v.alpha_max_deg)
        bank_now = current_trim(state)[1]
        sign_now = 0 if abs(bank_now) < 1e-9 else int(math.copysign(1.0, bank_now))
        return _steer_bank(
            ev,
            alpha,
            v,
            tol_m,
            max_iter,
            n_scan,
            t0,
            sign_now,
            float(_get(state, "speed_mps")),
            memory,
        )
    grid = (n_alpha, n_bank)
    return _steer_alpha_bank(ev, state, start, footprint, grid, slew, v, tol_m, max_iter, t0)
