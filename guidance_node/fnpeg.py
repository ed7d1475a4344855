"""Numerical predictor-corrector on the bank angle, FNPEG-like (`steer(mode="predictor_corrector")`).

The modern alternative to the 1961 scheme of `guidance_node.steering` (a
constant trim re-flown every cycle). Every guidance cycle, from the live state:

- the bank magnitude is a profile linear in the planet-relative speed V,
      |σ|(V) = clip(σ0 + (σf − σ0)(V0 − V)/(V0 − Vf), 0, bank max),
  V0 the current speed (so |σ| now is σ0), Vf the end-of-entry speed estimate,
  σf fixed. The predictor flies this profile in the kernel itself
  (`P_BANK_LAW = BANK_LAW_LINEAR`, `simnode.physics.laws.bank_law`): the
  law writes the bank command before every step's actuation, so the profile
  is flown under the vehicle's bank rate and acceleration limits, exactly as
  the autopilot will fly the commands.
- the corrector: one number u, ordered from the longest range to the shortest
  (`Knob`), such that the predicted landing is at zero along-track
  range-to-go (landing − destination along the current ground track). On a
  vehicle flown at trim (the capsule) u is σ0 in [0, bank max]. On a vehicle
  flown in α too (the glider) α joins the corrector: u runs along a path
  through (α, σ0) — α from max L/D up to the scenario's trim at a low σ0, then
  σ0 at that trim, then α up at a high σ0 — so α leaves its trim only when the
  bank alone runs out of range authority (the bank-only corrector missed the
  glider's dispersed destinations by up to 179 km for want of it). A warm
  bracket about the last cycle's u (two rows, one batch) or else a scan of u
  (one batch) gives a sign change, then regula falsi (Illinois). A skip-out
  counts as landing long, a trajectory that does not land (ground impact,
  timeout) as short.
- lateral: the sign of σ is kept (first cycle: the scenario's; wings level:
  the sign turning toward the destination) unless the predicted cross-track
  leaves a corridor. c_cur and c_opp are the predicted cross-track misses of
  the solved profile flown to the end with the current sign and with the
  other (one more row); the destination needs a fraction
      λ = −c_opp / (c_cur − c_opp)
  of the remaining flight on the current sign, and the sign reverses when
  λ < 0.5 − CORRIDOR_HALF (0.25): the corridor, CORRIDOR_HALF · |c_cur − c_opp|
  in metres, narrows with the lateral authority left, i.e. with speed (a
  cross-range corridor in the predictor's own terms rather than Apollo's
  heading-error table; the heading error to the destination only picks the
  sign from wings level). After a reversal σ0 is re-solved with the new sign.
  No reversal below V_LOCK_FACTOR · Vf (1.3 Vf, about 1500 m/s for the
  capsule): a reversal then costs more range and heading than it can buy
  back. The actuator's rate limits fly every reversal through wings level, in
  the sim and in the predictor alike.
- terminal phase, on a vehicle flown in α: below TERMINAL_V_FACTOR · Vf (10 Vf,
  about 2,900 m/s for the glider) the reversals end and a constant trim
  (α, σ), σ of either sign, is corrected by Newton on both the along- and the
  cross-track residual (`_terminal`): the two-parameter correction a high-L/D
  vehicle allows, the one the 1961 scheme uses all the way (with the limit
  feedback flown with it). On the glider the one-sign profile and its
  reversals leave a late cross-track that a bank magnitude alone cannot take
  out (0.6-2.5 km in the worst dispersions); this takes it out.
- limits: the altitude-rate feedback (`simnode.physics.laws.limit_feedback`,
  the idea of drag-tracking entry guidance: Shuttle's ḣ error term in its L/D
  command, Apollo's constant-drag and up-control phases; the lecture's load
  limit on the short-range edge of the footprint): when the profile that
  nulls the range would break a target (the load limit − LOAD_MARGIN_G, 0.5 g;
  the heat-rate limit × 0.95), the feedback joins the bank law — it lifts the
  bank toward lift up whenever ḣ is under the reference that brings the load
  (heat rate) to its target with no overshoot — and the range is solved again
  with it flown: predictive, because the predictor flies the very feedback
  the vehicle will, so the corrector plans the range around it. The live
  command is the law at the live state, the feedback reading the sensed load.
  It is kept if it nulls the range; else, or if even then a predicted peak
  breaks the hard limit, u is reduced (more lift up) to the largest value
  whose predicted path lands within the targets, the hard limits if no u
  meets the targets; the result is flagged (`reason = "limits"`).
  `limit_feedback=False` (pc_options) is the scheme without the feedback, the
  predicted peaks alone held to the limits: tests/unit/test_fnpeg.py shows a steep
  dispersed entry that breaks 10 g with it and holds 9.7 g with the feedback.

σf: FNPEG fixes the final bank and solves for the initial one. σf =
min(60°, 0.75 · bank max): cos 60° = 0.5 keeps half of the lift up at the end
(the capsule's low-speed range authority in both directions: more or less
lift up is a change of σ of either sign, well away from the 0° and 180° ends
of the cos σ range where the range sensitivity vanishes) and sin 60° = 0.87
of the lift sideways, which the reversals need to turn late in the entry.
(Tried on the capsule: σf = 30-52° lands as well laterally but peaks nearer
10 g; 75-120° runs out of range authority, misses of 2-85 km.) Vf: the predicted end-of-entry speed of the last cycle's solution
(first cycle: VF_DEFAULT_MPS, about the capsule's speed at the 100,000 ft
end of entry), held at least V_GAP_MPS under the current speed.

The output is a `Steering` (mode "predictor_corrector") whose `bank_deg` is
the law at the live state (sign · σ0, lifted by the limit feedback when it is
on: what the autopilot flies now) and whose `alpha_deg` is the corrector's α
(the current trim on the capsule); `converged` and `reachable`: the
along-track range-to-go nulled within the limits (the predicted cross-track
of the one-sign profile is what later reversals take out, not a miss).

The constants were tuned by hand on the lunar-return capsule and the lecture
glider (nominal and the first dispersions of seed 0), nowhere else.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from guidance_node.footprint import TrackFrame
from guidance_node.predictor import Prediction, _get
from guidance_node.results import Steering, SteeringMemory
from simnode.physics.frames import great_circle_m
from simnode.physics.laws import law_bank
from simnode.physics.layout import (
    BANK_LAW_LINEAR,
    K_ATTACHED,
    OUT_LANDED,
    OUT_SKIPPED_OUT,
    P_BANK_LAW,
    P_DENS_FACTOR,
    P_LAW_NMAX,
    P_LAW_QMAX,
    P_LAW_SIG0,
    P_LAW_SIGF,
    P_LAW_SIGN,
    P_LAW_TAU,
    P_LAW_TAUH,
    P_LAW_V0,
    P_LAW_VF,
    X_VX,
    X_VZ,
)
from simnode.physics.samebits import Singular, norm3, solve2

SIGMA_F_DEG = 60.0
VF_DEFAULT_MPS = 1200.0
V_GAP_MPS = 300.0
V_REF_MPS = 11000.0
V_LOCK_FACTOR = 1.3  # below V_LOCK_FACTOR · Vf the sign is held: no more reversals
CORRIDOR_HALF = 0.25  # reversal when the current sign is needed < 0.5 − half ...
CORRIDOR_HALF_SLOPE = 0.0  # ... half = CORRIDOR_HALF + CORRIDOR_HALF_SLOPE · V / V_REF
WARM_HALF_WIDTH_DEG = 4.0
LIMIT_SCAN = 9  # rows of the limit's scan of u below the range solution
TERMINAL_V_FACTOR = 10.0  # α-flown: reversals end, the terminal phase begins at this × Vf
TERMINAL_ITER = 6  # Newton steps of the terminal (α, σ0) correction
TERMINAL_MAX_STEP = np.array([5.0, 10.0])  # its step bounds, α and σ0 (deg)
ALPHA_UP_DEG = 27.0  # α_hi = α_ref + this at most (Knob)
SIGMA_LO_FRAC = 0.15  # σ0 on the α segments of the knob, × bank max
SIGMA_HI_FRAC = 0.85
LOAD_MARGIN_G = 0.5  # the limit feedback holds the load at the limit less this
HEAT_MARGIN = 0.05  # ... and the heat rate at the limit × (1 − this)
FEEDBACK_TAU_S = 10.0  # approach time constant of the limit feedback
FEEDBACK_TAUH_S = 5.0  # its altitude-rate loop's
BIG_M = 1.0e8  # along-track residual of a trajectory that does not land


def sigma_f_deg(vehicle) -> float:
    return min(SIGMA_F_DEG, 0.75 * vehicle.bank_max_deg)


def corridor_half(speed_mps: float) -> float:
    return min(0.45, CORRIDOR_HALF + CORRIDOR_HALF_SLOPE * speed_mps / V_REF_MPS)


def bearing_deg(lat_deg, lon_deg, lat2_deg, lon2_deg) -> float:
    """Initial great-circle bearing (deg from north, clockwise) from point 1 to point 2."""
    p1, p2 = math.radians(lat_deg), math.radians(lat2_deg)
    dl = math.radians(lon2_deg - lon_deg)
    y = math.sin(dl) * math.cos(p2)
    x = math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl)
    return math.degrees(math.atan2(y, x))


def heading_error_deg(state, dest) -> float:
    """Heading − bearing to the destination, in (−180, 180]; > 0: the destination is left."""
    b = bearing_deg(float(_get(state, "lat_deg")), float(_get(state, "lon_deg")), dest[0], dest[1])
    return (float(_get(state, "heading_deg")) - b + 180.0) % 360.0 - 180.0


class Knob:
    """The corrected parameter: one number u ordered from the longest range to the shortest.

    Flown at trim (the capsule; `steering.auto_mode` bank_only): u is σ0 (deg) in
    [0, bank max], α held at the current trim. Flown in α too (the glider): α joins
    the corrector along a path of three segments through (α, σ0),
        u ∈ [0, 1]  α from α_lo (max L/D) up to α_ref, σ0 = σ_lo: more range than
                    lift up at α_ref can give,
        u ∈ [1, 2]  α = α_ref, σ0 from σ_lo to σ_hi: bank modulation, as the capsule,
        u ∈ [2, 3]  σ0 = σ_hi, α from α_ref up to α_hi: less range than σ_hi gives,
    so range falls monotonically with u (L/D falls with α above max L/D, and with
    the bank) and the corrector stays the one-dimensional regula falsi; α leaves
    α_ref (the scenario's trim, where the vehicle was meant to fly) only when the
    bank alone runs out of range authority, and σ0 stays in [σ_lo, σ_hi] there, so
    some bank (sideways lift for the reversals) is always left. α_hi = α_ref +
    ALPHA_UP_DEG at most: above it the lift (and the lateral authority) vanishes."""

    def __init__(self, vehicle, alpha_now, alpha_ref=None):
        self.bmax = vehicle.bank_max_deg
        self.flies_alpha = alpha_ref is not None
        if not self.flies_alpha:
            self.alpha = alpha_now
            self.lo, self.hi = 0.0, self.bmax
            self.half = WARM_HALF_WIDTH_DEG
            return
        a = np.linspace(vehicle.alpha_min_deg, vehicle.alpha_max_deg, 161)
        cl, cd = vehicle.coefficients(a)
        ld = np.where(cd > 0, cl / np.where(cd > 0, cd, 1.0), 0.0)
        self.alpha_ref = float(alpha_ref)
        self.alpha_lo = min(float(a[int(np.argmax(ld))]), self.alpha_ref)
        self.alpha_hi = max(
            min(vehicle.alpha_max_deg, self.alpha_ref + ALPHA_UP_DEG), self.alpha_ref
        )
        self.s_lo = SIGMA_LO_FRAC * self.bmax
        self.s_hi = SIGMA_HI_FRAC * self.bmax
        self.lo, self.hi = 0.0, 3.0
        self.half = WARM_HALF_WIDTH_DEG / max(1e-9, self.s_hi - self.s_lo)

    def at(self, u) -> tuple[np.ndarray, np.ndarray]:
        """(α, σ0) in degrees for each u."""
        u = np.clip(np.atleast_1d(np.asarray(u, float)), self.lo, self.hi)
        if not self.flies_alpha:
            return np.full(len(u), self.alpha), u
        a1 = self.alpha_lo + np.clip(u, 0, 1) * (self.alpha_ref - self.alpha_lo)
        a3 = self.alpha_ref + np.clip(u - 2, 0, 1) * (self.alpha_hi - self.alpha_ref)
        alpha = np.where(u < 1, a1, np.where(u > 2, a3, self.alpha_ref))
        sig = self.s_lo + np.clip(u - 1, 0, 1) * (self.s_hi - self.s_lo)
        return alpha, sig

    def grid(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, 19 if self.flies_alpha else 13)


def law_rows(P, sig0_deg, sign, sigf_deg, v0, vf, limits=None):
    """Write the bank law (profile, sign, limit feedback) into parameter rows P.

    limits: (load g, heat rate W/m², τ s, τ_h s) of the altitude-rate feedback, or None."""
    P[:, P_BANK_LAW] = BANK_LAW_LINEAR
    P[:, P_LAW_SIG0] = np.radians(sig0_deg)
    P[:, P_LAW_SIGF] = np.radians(sigf_deg)
    P[:, P_LAW_V0] = v0
    P[:, P_LAW_VF] = vf
    P[:, P_LAW_SIGN] = np.where(np.asarray(sign) >= 0, 1.0, -1.0)
    if limits is not None:
        P[:, P_LAW_NMAX], P[:, P_LAW_QMAX], P[:, P_LAW_TAU], P[:, P_LAW_TAUH] = limits


def feedback_limits(model, on: bool = True):
    """The limit feedback's parameters for a model: the targets (`targets`, 0: none), the
    time constants (None: off, or no limit)."""
    n, q = targets(model)
    n, q = (0.0 if not math.isfinite(n) else n), (0.0 if not math.isfinite(q) else q)
    if not on or (n <= 0.0 and q <= 0.0):
        return None
    return (n, q, FEEDBACK_TAU_S, FEEDBACK_TAUH_S)


def predict_profile(
    predictor, state, alpha_deg, sig0_deg, sign, sigf_deg, v0, vf, slew=None, limits=None
) -> Prediction:
    """Fly the linear-in-speed bank profile from `state`, one row per σ0 (deg); α, sign
    and σf one per row or one for all; limits: the altitude-rate feedback's
    (`feedback_limits`)."""
    sig0 = np.atleast_1d(np.asarray(sig0_deg, float))
    alpha = np.broadcast_to(np.asarray(alpha_deg, float), sig0.shape)
    sign = np.broadcast_to(np.asarray(sign, float), sig0.shape)
    sigf_deg = np.broadcast_to(np.asarray(sigf_deg, float), sig0.shape)
    trims = np.stack([alpha, sign * sig0], axis=1)
    return predictor.predict(
        state, trims, slew, tune=lambda P: law_rows(P, sig0, sign, sigf_deg, v0, vf, limits)
    )


def live_bank_deg(
    predictor, state, alpha_deg, sig0_deg, sign, sigf_deg, v0, vf, limits=None
) -> float:
    """The law's bank command at the live state: the profile at its speed (σ0 at V0),
    lifted by the limit feedback. The feedback reads the load and heat rate the vehicle
    senses now: the model's at the state times the instantaneous sensed-drag ratio (the
    predictions fly the filtered estimate)."""
    al = predictor._alpha(float(_get(state, "alpha_deg", default=alpha_deg)))
    x, a, c, k = predictor._start_x(state, al, sign * sig0_deg)
    P = predictor.p.copy()[None, :]
    ratio = predictor.measured_ratio(state)
    P[0, P_DENS_FACTOR] = ratio if ratio is not None else predictor.density_factor
    law_rows(P, np.array([sig0_deg]), sign, sigf_deg, v0, vf, limits)
    return math.degrees(
        law_bank(x, math.radians(al), k[K_ATTACHED], P[0], predictor.lnrho, predictor.aero)
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Landing:
    """One profile of the corrector's knob, flown: where it lands against the
    destination."""

    prediction: Prediction
    row: int
    along_m: float  # landing − destination along the track (±BIG_M: skip, short)
    cross_m: float
    valid: bool


@dataclasses.dataclass(frozen=True, kw_only=True)
class _TerminalTrim:
    """The terminal phase's constant trim and where it lands."""

    alpha_deg: float
    bank_deg: float
    prediction: Prediction
    row: int
    residual_m: np.ndarray  # (2,) along, cross
    trajectories: int


class _PC:
    """One cycle's evaluations: knob u → (prediction row, along residual, cross, valid)."""

    def __init__(self, predictor, state, dest, frame, knob, sign, sigf, v0, vf, slew, limits):
        self.pr, self.state, self.dest, self.frame = predictor, state, dest, frame
        self.knob, self.sign, self.sigf, self.v0, self.vf, self.slew = (
            knob,
            sign,
            sigf,
            v0,
            vf,
            slew,
        )
        self.limits = limits
        self.da, self.dc = (float(q) for q in frame.coords(dest[0], dest[1]))
        self.n = 0
        self.batches = 0
        self.seen: dict[float, _Landing] = {}

    def __call__(self, us):
        us = [float(u) for u in us]
        alpha, sig0 = self.knob.at(us)
        p = predict_profile(
            self.pr,
            self.state,
            alpha,
            sig0,
            self.sign,
            self.sigf,
            self.v0,
            self.vf,
            self.slew,
            self.limits,
        )
        self.n += len(p)
        self.batches += 1
        a, c = self.frame.coords(p.lat_deg, p.lon_deg)
        out = []
        for i, s in enumerate(us):
            if p.outcome[i] == OUT_LANDED:
                f = float(a[i] - self.da)
            elif p.outcome[i] == OUT_SKIPPED_OUT:
                f = BIG_M  # skips out: too long
            else:
                f = -BIG_M  # does not reach the end of entry: too short
            ok = bool(p.valid[i])
            rec = _Landing(prediction=p, row=i, along_m=f, cross_m=float(c[i] - self.dc), valid=ok)
            self.seen[s] = rec
            out.append(rec)
        return out


def _solve(ev: _PC, tol_along, max_iter, warm):
    """u with zero along-track residual: (u, converged, iterations)."""
    kn = ev.knob
    bracket = None
    iters = 0
    if warm is not None:
        lo, hi = max(kn.lo, warm - kn.half), min(kn.hi, warm + kn.half)
        r = ev([lo, hi])
        if r[0].along_m >= 0.0 >= r[1].along_m:
            bracket = [lo, r[0].along_m, hi, r[1].along_m]
    if bracket is None:
        grid = kn.grid() if kn.hi > kn.lo else np.array([kn.lo])
        r = ev(grid)
        fs = [q.along_m for q in r]
        for j in range(len(grid) - 1):
            if fs[j] >= 0.0 >= fs[j + 1]:
                bracket = [float(grid[j]), fs[j], float(grid[j + 1]), fs[j + 1]]
                break
        if bracket is None:
            # no sign change: all long (or skipping out: f = BIG_M, all alike) → the least
            # range the knob has; all short → the most; else the best of the scan
            if all(f > 0.0 for f in fs):
                k = len(grid) - 1
            elif all(f < 0.0 for f in fs):
                k = 0
            else:
                k = int(np.argmin(np.abs(fs)))
            return float(grid[k]), False, iters
    a, fa, b, fb = bracket
    side = 0
    best = a if abs(fa) < abs(fb) else b
    if min(abs(fa), abs(fb)) <= tol_along:
        return best, True, iters
    for _ in range(max_iter):
        iters += 1
        if fa == fb:
            break
        m = (a * fb - b * fa) / (fb - fa)
        if not (a < m < b):
            m = 0.5 * (a + b)
        f = ev([m])[0].along_m
        if abs(f) < abs(ev.seen[best].along_m):
            best = m
        if abs(f) <= tol_along or b - a < 1e-6:
            return m, abs(f) <= tol_along, iters
        if f > 0.0:  # still long: more bank
            a, fa = m, f
            if side == 1:
                fb *= 0.5
            side = 1
        else:
            b, fb = m, f
            if side == -1:
                fa *= 0.5
            side = -1
    return best, False, iters


def targets(model) -> tuple[float, float]:
    """The peaks a plan may reach: the load and heat-rate limits less the margins
    (inf: no limit). What the predicted peaks are held to and the feedback aims at."""
    n = model.load_limit_g - LOAD_MARGIN_G if model.load_limit_g > 0 else math.inf
    q = model.heat_limit_wpm2 * (1.0 - HEAT_MARGIN) if model.heat_limit_wpm2 > 0 else math.inf
    return n, q


def _within(rec, tgt) -> bool:
    """The predicted peaks of an evaluation within the targets (`targets`)."""
    p, i = rec.prediction, rec.row
    return bool(p.peak_load_g[i] <= tgt[0] and p.peak_heat_rate_wpm2[i] <= tgt[1])


def _limit(ev: _PC, u, iters, tgt, hard=None):
    """Reduce u (more lift up) until the predicted path lands with its peaks within the
    targets: the largest such u ≤ the range solution, from a scan of [lo, u] (one batch)
    refined by bisection toward the next u up. (A path that skips out has a low peak but
    does not count.) When no u of the scan keeps within the targets, the hard limits
    `hard` (the targets without their margins) take their place: the margin is given up
    before the range is; when none keeps within those either, the range solution stays
    (the least bad: flagged). (u, limited, iters)."""

    def good(rec, t):
        return rec.prediction.outcome[rec.row] == OUT_LANDED and _within(rec, t)

    if _within(ev.seen[u], tgt) or (
        ev.limits is not None and hard is not None and _within(ev.seen[u], hard)
    ):
        # with the feedback flown, within the hard limits is enough: the margin is the
        # live feedback's, for what the prediction gets wrong
        return u, False, iters
    lo = ev.knob.lo
    us = [float(q) for q in np.linspace(lo, u, LIMIT_SCAN)[:-1]]
    ev(us)
    for t in (tgt, hard) if hard is not None and hard != tgt else (tgt,):
        ok = [q for q in us if good(ev.seen[q], t)]
        if not ok:
            continue
        g = max(ok)
        bad = min([q for q in us if q > g] + [u])
        for _ in range(8):
            iters += 1
            m = 0.5 * (g + bad)
            if good(ev([m])[0], t):
                g = m
            else:
                bad = m
        return g, True, iters
    return u, True, iters


def _terminal(
    pr, state, dest, frame, v0, vf, slew, limits, alpha, bank, tol_m, max_iter=TERMINAL_ITER
):
    """The terminal phase on a vehicle flown in α (no more reversals): a constant trim
    (α, σ), σ of either sign, both corrected to null the along- and the cross-track
    residual together (2 × 2 Newton on the predictor, the Jacobian by finite
    differences, base and the two perturbations in one batch, steps bounded), the limit
    feedback flown with it. The 2-parameter correction a high-L/D vehicle allows: the
    bank magnitude alone cannot take out a cross-track error once the reversals are over.
    Returns (α, σ, prediction, row, (along, cross), trajectories) of the best valid
    evaluation, or None."""
    v = pr.vehicle
    da, dc = (float(q) for q in frame.coords(dest[0], dest[1]))
    n = 0

    def fly(xs):
        nonlocal n
        mag = np.abs(xs[:, 1])
        p = predict_profile(
            pr, state, xs[:, 0], mag, np.where(xs[:, 1] >= 0, 1.0, -1.0), mag, v0, vf, slew, limits
        )
        n += len(p)
        a, c = frame.coords(p.lat_deg, p.lon_deg)
        r = np.stack([a - da, c - dc], axis=1)
        r[~p.valid] = np.nan
        return p, r

    x = np.array([alpha, bank], float)
    lo = np.array([v.alpha_min_deg, -v.bank_max_deg])
    hi = np.array([v.alpha_max_deg, v.bank_max_deg])
    h = np.array([0.1, 0.2])
    best = None
    for _ in range(max_iter):
        xs = np.array([x, x + [h[0], 0.0], x + [0.0, h[1]]])
        p, r = fly(xs)
        if not np.all(np.isfinite(r)):
            break
        m = float(np.hypot(*r[0]))
        if best is None or m < best[0]:
            best = (m, float(x[0]), float(x[1]), p, 0, (float(r[0, 0]), float(r[0, 1])))
        if m <= tol_m:
            break
        J = np.stack([(r[1] - r[0]) / h[0], (r[2] - r[0]) / h[1]], axis=1)
        try:
            step = -solve2(J, r[0])
        except Singular:
            break
        x_new = np.clip(x + np.clip(step, -TERMINAL_MAX_STEP, TERMINAL_MAX_STEP), lo, hi)
        if np.allclose(x_new, x):
            break
        x = x_new
    if best is None:
        return None
    _, al, bk, p, i, res = best
    return _TerminalTrim(
        alpha_deg=al, bank_deg=bk, prediction=p, row=i, residual_m=res, trajectories=n
    )


def steer_predictor_corrector(
    predictor,
    state,
    destination,
    frame,
    alpha_deg,
    tol_m=100.0,
    max_iter=15,
    slew=None,
    start=None,
    t0=None,
    alpha_ref=None,
    limit_feedback=True,
    *,
    memory: SteeringMemory,
):
    """One cycle (see the module doc). alpha_deg: the current trim α; alpha_ref: the α the
    corrector returns to (α joins the corrector, `Knob`), None for a vehicle flown at
    trim; limit_feedback: the altitude-rate limit feedback on (off: only the predicted
    peaks reduce σ0, kept to measure the feedback against); memory:
    the flight's `SteeringMemory` (the warm starts and the final speed of the last cycle)."""
    t0 = time.perf_counter() if t0 is None else t0
    v = predictor.vehicle
    dest = tuple(destination)
    speed = float(_get(state, "speed_mps"))
    bank_now = float(_get(state, "bank_cmd_deg", "bank_deg"))
    # the sign of the last command, or (wings level) the one turning toward the destination
    dpsi = heading_error_deg(state, dest)
    sign = math.copysign(1.0, bank_now) if bank_now != 0.0 else (-1.0 if dpsi > 0 else 1.0)
    vf_est = memory.pc_final_speed_mps
    vf = min(vf_est if vf_est else VF_DEFAULT_MPS, speed - V_GAP_MPS)
    sigf = sigma_f_deg(v)
    knob = Knob(v, alpha_deg, alpha_ref)
    m = predictor.model
    # without the feedback: the predicted peaks held to the limits
    hard = (
        m.load_limit_g if m.load_limit_g > 0 else math.inf,
        m.heat_limit_wpm2 if m.heat_limit_wpm2 > 0 else math.inf,
    )
    tgt = targets(m) if limit_feedback else hard
    u_last = memory.pc_knob
    warm = u_last if (start is not None and u_last is not None) else None
    ev = _PC(predictor, state, dest, frame, knob, sign, sigf, speed, vf, slew, None)
    u, conv, iters = _solve(ev, 0.25 * tol_m, max_iter, warm)
    # the limits: when the profile that nulls the range breaks a target, the altitude-rate
    # feedback joins the law and the range is solved again with it flown
    limits = None
    fb = feedback_limits(predictor.model, limit_feedback)
    if fb is not None and not _within(ev.seen[u], tgt):
        ev_f = _PC(predictor, state, dest, frame, knob, sign, sigf, speed, vf, slew, fb)
        ev_f.n = ev.n
        u_f, conv_f, it2 = _solve(ev_f, 0.25 * tol_m, max_iter, u)
        iters += it2
        ev.n = ev_f.n
        # kept if it nulls the range (or the plan without it does not either); else the
        # plan without it, σ0 reduced by `_limit` below
        if conv_f or not conv:
            limits, ev, u, conv = fb, ev_f, u_f, conv_f
    # lateral: the cross-track corridor. c_cur, c_opp: the predicted cross-track of the
    # profile flown to the end with the current sign and with the other; the destination
    # needs a fraction lam = −c_opp / (c_cur − c_opp) of the remaining flight on the
    # current sign. Reverse when lam < 0.5 − CORRIDOR_HALF (the corridor in metres,
    # CORRIDOR_HALF · |c_cur − c_opp|, narrows with the lateral authority left, i.e.
    # with speed); no reversal below V_LOCK_FACTOR · Vf.
    reversed_ = False
    here = ev.seen[u]
    p0, i0, c_cur = here.prediction, here.row, here.cross_m
    v_lock = (TERMINAL_V_FACTOR if knob.flies_alpha else V_LOCK_FACTOR) * (
        vf_est if vf_est else VF_DEFAULT_MPS
    )
    if speed > v_lock and knob.at(u)[1][0] > 0.0 and p0.outcome[i0] == OUT_LANDED:
        ev_o = _PC(predictor, state, dest, frame, knob, -sign, sigf, speed, vf, slew, limits)
        c_opp = ev_o([u])[0].cross_m
        ev.n += ev_o.n
        span = c_cur - c_opp
        if abs(span) > 1.0:
            lam = -c_opp / span
            if lam < 0.5 - corridor_half(speed):
                reversed_ = True
                ev_r = _PC(
                    predictor, state, dest, frame, knob, -sign, sigf, speed, vf, slew, limits
                )
                ev_r.n = ev.n
                sign, ev = -sign, ev_r
                u, conv, it2 = _solve(ev, 0.25 * tol_m, max_iter, u)
                iters += it2
    u, limited, iters = _limit(ev, u, iters, tgt, hard)
    memory.pc_knob = u
    got = ev.seen[u]
    p, i, f, c, ok = got.prediction, got.row, got.along_m, got.cross_m, got.valid
    alpha_u, sig0_u = (float(q[0]) for q in knob.at(u))
    terminal = False
    if knob.flies_alpha and speed <= v_lock and not limited and p.outcome[i] == OUT_LANDED:
        # no more reversals: α and σ0 null the along and the cross track together
        # from the last cycle's terminal trim (warm), else from the corrector's answer
        t = None
        warm_t = memory.pc_terminal if start is not None else None
        for x0 in ([warm_t] if warm_t is not None else []) + [(alpha_u, sign * sig0_u)]:
            t = _terminal(
                predictor, state, dest, frame, speed, vf, slew, limits, x0[0], x0[1], 0.25 * tol_m
            )
            if t is not None:
                ev.n += t.trajectories
                if math.hypot(*t.residual_m) <= tol_m:
                    break
        if t is not None:
            if math.hypot(*t.residual_m) < math.hypot(f, c):
                memory.pc_terminal = (t.alpha_deg, t.bank_deg)
                alpha_u, p, i = t.alpha_deg, t.prediction, t.row
                sign, sig0_u = math.copysign(1.0, t.bank_deg), abs(t.bank_deg)
                sigf = abs(t.bank_deg)
                f, c = t.residual_m
                ok = bool(p.valid[i])
                conv = conv or math.hypot(f, c) <= tol_m
                terminal = True
    if p.outcome[i] == OUT_LANDED:
        memory.pc_final_speed_mps = norm3(p.X[i, X_VX : X_VZ + 1])
    bank_cmd = live_bank_deg(predictor, state, alpha_u, sig0_u, sign, sigf, speed, vf, limits)
    R = predictor.model.planet.radius_m
    miss = float(great_circle_m(p.lat_deg[i], p.lon_deg[i], dest[0], dest[1], R))
    reason, detail = None, ""
    converged = conv and not limited and ok
    f_solve = f
    f = float(frame.coords(p.lat_deg[i], p.lon_deg[i])[0] - ev.da)  # the true residual
    if limited:
        reason = "limits"
        detail = "σ0 reduced (more lift up) to hold the predicted load / heat-rate peak"
    elif not conv:
        reason = "too_short" if f_solve > 0 else "too_long"
        detail = "no (α, σ0) of the corrector nulls the along-track range-to-go"
    # reachable: along-track matched within the limits (the cross-track residual of the
    # one-sign profile is the reversals' to take out, not a miss)
    reachable = bool(ok) and converged
    if reachable and abs(bank_cmd - sign * sig0_u) > 0.05:
        detail = "limit feedback" + (", bank reversal" if reversed_ else "")
    elif reachable:
        detail = (
            "terminal phase: α and σ0 corrected"
            if terminal
            else ("bank reversal" if reversed_ else "")
        )
    return Steering(
        mode="predictor_corrector",
        alpha_deg=alpha_u,
        bank_deg=float(bank_cmd),
        predicted_lat_deg=float(p.lat_deg[i]),
        predicted_lon_deg=float(p.lon_deg[i]),
        predicted_miss_m=miss,
        along_track_miss_m=float(f),
        cross_track_miss_m=float(c),
        peak_load_g=float(p.peak_load_g[i]),
        peak_heat_rate_wpm2=float(p.peak_heat_rate_wpm2[i]),
        outcome=p.outcome_name(i),
        near_skip=bool(p.near_skip[i]),
        time_to_go_s=float(p.time_to_go_s[i]),
        reachable=reachable,
        converged=converged,
        reason=None if reachable else reason,
        detail=detail,
        nearest_reachable=None if reachable else (float(p.lat_deg[i]), float(p.lon_deg[i])),
        destination=dest,
        iterations=iters,
        trajectories=ev.n,
        residual_m=(float(f), float(c)),
        density_factor=p.density_factor,
        compute_ms=(time.perf_counter() - t0) * 1e3,
    )


def one_sign_reach(predictor, state, destination, alpha_ref=None, slew=False):
    """Where the two one-sign plans that null the range land across the track: the
    predictor-corrector's first solve for each sign of σ, flown to the end with no
    reversal. Returns ((converged, cross-track m) for σ < 0, the same for σ > 0). The
    destination is within the lateral reach when the two land on either side of it:
    reversals can then put it anywhere between (what `montecarlo` calls the destination
    inside the true footprint, with a predictor told the true world)."""
    v = predictor.vehicle
    speed = float(_get(state, "speed_mps"))
    frame = TrackFrame.of_state(state, predictor.model.planet.radius_m)
    alpha = float(_get(state, "alpha_cmd_deg", "alpha_deg"))
    out = []
    for sign in (-1.0, 1.0):
        ev = _PC(
            predictor,
            state,
            tuple(destination),
            frame,
            Knob(v, alpha, alpha_ref),
            sign,
            sigma_f_deg(v),
            speed,
            min(VF_DEFAULT_MPS, speed - V_GAP_MPS),
            slew,
            None,
        )
        u, conv, _ = _solve(ev, 25.0, 15, None)
        out.append((bool(conv), float(ev.seen[u].cross_m)))
    return tuple(out)
