"""Fixed-step integration with events, one trajectory or a batch.

RK4 (classical, fixed step): deterministic and cheap, and the step is a
parameter, so the sim node (0.01 s) and the guidance predictor (2 s) step the
very same kernel. tests/validation/test_convergence.py compares both steps
against scipy's DOP853 at tight tolerance.

Each step: (1) the attitude actuator moves the actual α, σ toward the
command within the vehicle's rate and acceleration limits; (2) one RK4 step
with the attitude held; (3) events: every event function that changes sign
over the step is located inside it (Illinois regula falsi on the RK4
sub-step from the step's start, to 1e-7 of a step); a terminal event
(end of entry, skip-out, ground impact) ends the trajectory at the located
state, other events (limits, first dip, match point) are logged with their
located time and the step goes on unchanged, so that finding an event never
changes the trajectory. One exception, on purpose: with the drag body set to go
at the match point, it goes at the located time, and the rest of the step is
flown clean (`_jettison_in_step`); the step grid is kept. (4) A step whose end
state is not finite (a vehicle or planet the fixed step cannot hold, e.g. a heat
sink whose time constant is shorter than the step) is not taken: the trajectory
ends there with OUT_NUMERICAL_ERROR, the variable in K_BAD_VAR, at the last
finite state.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from simnode.physics.aero import coefficients
from simnode.physics.dynamics import _deriv, deriv_observe, deriv_observe_held, observe_held
from simnode.physics.heating import radiation_equilibrium_temp
from simnode.physics.laws import law_bank
from simnode.physics.layout import (
    A_ALPHA,
    A_ALPHA_RATE,
    A_BANK,
    A_BANK_RATE,
    C_ALPHA,
    C_ATTACHED,
    C_BANK,
    EV_END_OF_ENTRY,
    EV_ENTRY_INTERFACE,
    EV_FIRST_DIP,
    EV_GROUND_IMPACT,
    EV_HEAT_LIMIT_START,
    EV_JETTISON,
    EV_LOAD_LIMIT_START,
    EV_MATCH_POINT,
    EV_NUMERICAL_ERROR,
    EV_SKIP_OUT,
    EV_TIMEOUT,
    JETTISON_GLIDE_MATCH,
    JETTISON_MATCH_POINT,
    K_APOGEE_ALT,
    K_ATTACHED,
    K_BAD_VAR,
    K_DIP_ALT,
    K_DIP_FOUND,
    K_ENTERED,
    K_HEAT_OVER,
    K_JETT_PENDING,
    K_LOAD_OVER,
    K_LOAD_PREV1,
    K_LOAD_PREV2,
    K_MATCH_ALT,
    K_MATCH_SPEED,
    K_MATCH_VR,
    K_NEV,
    K_OUTCOME,
    K_PEAK_LOAD,
    K_PEAK_Q,
    K_PEAK_TRAD,
    K_PEAK_TS,
    K_STEP,
    K_T,
    K_T_DIP,
    K_T_JETTISON,
    K_T_PEAK_LOAD,
    K_T_PEAK_Q,
    NP,
    NX,
    O_ALT,
    O_LIFT_RESID,
    O_LOAD,
    O_Q,
    O_SPEED,
    O_TS,
    O_VR,
    OUT_FLYING,
    OUT_GROUND_IMPACT,
    OUT_LANDED,
    OUT_NUMERICAL_ERROR,
    OUT_SKIPPED_OUT,
    OUT_TIMEOUT,
    P_ALPHA_ACC_MAX,
    P_ALPHA_MAX,
    P_ALPHA_MIN,
    P_ALPHA_RATE_MAX,
    P_BANK_ACC_MAX,
    P_BANK_LAW,
    P_BANK_MAX,
    P_BANK_RATE_MAX,
    P_H_EI,
    P_H_END,
    P_HEAT_LIMIT,
    P_JETTISON_MODE,
    P_LOAD_LIMIT,
    P_STOP_APOGEE,
    P_T_MAX,
    P_V_END,
    X_Q,
    X_TS,
)

# The scratch rows of `advance` (w, SCRATCH_SHAPE): a step's start and end states and
# their observables; the located sub-step's state and observables (an event's, read
# by the callers after a call); RK4's stages; the derivatives at the step's start and
# end; and the cross-call cache (the memo of the last step, the p it was made with).
(W_X0, W_O0, W_X1, W_O1, W_XS, W_OS, W_K1, W_K2, W_K3, W_K4, W_XT, W_K0, W_DX1, W_MEMO, W_PCOPY) = (
    range(15)
)
SCRATCH_SHAPE = (18, 16)  # rows W_PCOPY..17 hold the p copy
# W_MEMO: valid, α, σ, drag-body flag, CL, CD, cos σ, sin σ of the last step
assert (SCRATCH_SHAPE[0] - W_PCOPY) * SCRATCH_SHAPE[1] >= NP

# event-function kinds for `_value`; floats, not ints: numba compiles a callee once per
# integer *literal* argument, and `_locate` would be compiled seven times
F_ALT_EI, F_ALT_END, F_SPEED_END, F_ALT_GROUND, F_LOAD, F_HEAT, F_VR, F_LIFT = map(float, range(8))
# the over-limit intervals: (event function, tracker slot, start event, limit in p)
_LIMIT_EVENTS = (
    (F_LOAD, K_LOAD_OVER, EV_LOAD_LIMIT_START, P_LOAD_LIMIT),
    (F_HEAT, K_HEAT_OVER, EV_HEAT_LIMIT_START, P_HEAT_LIMIT),
)


@njit(cache=True)
def rk4(x, alpha, bank, att, p, lnrho, aero, dt, out, w):
    """One classical RK4 step of dt from x into out (w: scratch rows W_K1..W_XT)."""
    cl, cd = coefficients(alpha, p, aero)
    cs, sn = math.cos(bank), math.sin(bank)
    k1 = w[W_K1]
    _deriv(x, cl, cd, cs, sn, att, p, lnrho, k1)
    _rk4_from(x, k1, cl, cd, cs, sn, att, p, lnrho, dt, out, w)


@njit(cache=True)
def _rk4_from(x, k1, cl, cd, cs, sn, att, p, lnrho, dt, out, w):
    """RK4 from x given its derivative k1, the attitude held as (CL, CD, cos σ,
    sin σ) over the step: the integrator has k1 from the last step's end."""
    k2, k3, k4, xt = w[W_K2], w[W_K3], w[W_K4], w[W_XT]
    for j in range(NX):
        xt[j] = x[j] + 0.5 * dt * k1[j]
    _deriv(xt, cl, cd, cs, sn, att, p, lnrho, k2)
    for j in range(NX):
        xt[j] = x[j] + 0.5 * dt * k2[j]
    _deriv(xt, cl, cd, cs, sn, att, p, lnrho, k3)
    for j in range(NX):
        xt[j] = x[j] + dt * k3[j]
    _deriv(xt, cl, cd, cs, sn, att, p, lnrho, k4)
    for j in range(NX):
        out[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


# the same, inlined into advance's step (4 of its 5 force evaluations): the call and
# its array views cost 7 % of a step; the cold callers keep the call
_rk4_from_inline = njit(cache=True, inline="always")(getattr(_rk4_from, "py_func", _rk4_from))


@njit(cache=True)
def _track(pos, rate, target, vmax, amax, dt):
    """Time-optimal move of pos toward target under |rate| ≤ vmax, |d rate/dt| ≤ amax.

    A limit ≤ 0 means none. The rate is aimed at the largest value from which
    the discrete axis can still stop at the target, v with e = v²/(2a) + v dt/2
    (braking a dt per step, trapezoidal position), so it arrives without
    overshoot and with a rate of at most a dt; a step that would cross the
    target lands on it at rest.
    """
    e = target - pos
    if (e == 0.0 and rate == 0.0) or (amax <= 0.0 and vmax <= 0.0):
        return target, 0.0
    if amax > 0.0:
        adt = amax * dt
        v_des = math.copysign(adt * (math.sqrt(0.25 + 2.0 * abs(e) / (adt * dt)) - 0.5), e)
    else:
        v_des = e / dt
    if vmax > 0.0 and abs(v_des) > vmax:
        v_des = math.copysign(vmax, v_des)
    dv = v_des - rate
    if amax > 0.0:
        if dv > adt:
            dv = adt
        elif dv < -adt:
            dv = -adt
    new_rate = rate + dv
    new_pos = pos + 0.5 * (rate + new_rate) * dt
    if (target - new_pos) * e <= 0.0:
        return target, 0.0
    return new_pos, new_rate


@njit(cache=True)
def actuate(a, c, p, dt):
    """Move the actual attitude a toward the command c within the vehicle's limits."""
    tgt = min(max(c[C_ALPHA], p[P_ALPHA_MIN]), p[P_ALPHA_MAX])
    a[A_ALPHA], a[A_ALPHA_RATE] = _track(
        a[A_ALPHA], a[A_ALPHA_RATE], tgt, p[P_ALPHA_RATE_MAX], p[P_ALPHA_ACC_MAX], dt
    )
    tgt = min(max(c[C_BANK], -p[P_BANK_MAX]), p[P_BANK_MAX])
    a[A_BANK], a[A_BANK_RATE] = _track(
        a[A_BANK], a[A_BANK_RATE], tgt, p[P_BANK_RATE_MAX], p[P_BANK_ACC_MAX], dt
    )


@njit(cache=True, inline="always")
def _value(kind, o, p):
    if kind == F_ALT_EI:
        return o[O_ALT] - p[P_H_EI]
    if kind == F_ALT_END:
        return o[O_ALT] - p[P_H_END]
    if kind == F_SPEED_END:
        return o[O_SPEED] - p[P_V_END]
    if kind == F_ALT_GROUND:
        return o[O_ALT]
    if kind == F_LOAD:
        return o[O_LOAD] - p[P_LOAD_LIMIT]
    if kind == F_HEAT:
        return o[O_Q] - p[P_HEAT_LIMIT]
    if kind == F_VR:
        return o[O_VR]
    return o[O_LIFT_RESID]


@njit(cache=True)
def _locate(kind, x0, k0, f0, f1, dt, cl, cd, cs, sn, att, p, lnrho, w):
    """τ in (0, dt] where event function `kind` crosses zero on the RK4 sub-step
    from x0 (whose derivative is k0)."""
    xs, os = w[W_XS], w[W_OS]
    a, b, fa, fb = 0.0, dt, f0, f1
    side = 0
    tau = dt
    for _ in range(60):
        if fb == fa:
            break
        tau = (a * fb - b * fa) / (fb - fa)
        if tau <= a or tau >= b:
            tau = 0.5 * (a + b)
        _rk4_from(x0, k0, cl, cd, cs, sn, att, p, lnrho, tau, xs, w)
        observe_held(xs, cl, cd, cs, sn, att, p, lnrho, os)
        ft = _value(kind, os, p)
        if ft * fb > 0.0:
            b, fb = tau, ft
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = tau, ft
            if side == 1:
                fb *= 0.5
            side = 1
        if b - a <= 1e-7 * dt or ft == 0.0:
            break
    return tau


@njit(cache=True, inline="always")
def _non_finite(o, x):
    """Is state x (with its observables o) non-finite? The altitude and speed are if
    any of position and velocity is: one test on values at hand, not eight."""
    z = (o[O_ALT] + o[O_SPEED]) + (x[X_Q] + x[X_TS])
    return z - z != 0.0


@njit(cache=True)
def _first_non_finite(x):
    """The index of the first NaN or ±inf in x, −1 if none."""
    for j in range(NX):
        if not math.isfinite(x[j]):
            return j
    return -1


@njit(cache=True)
def _numerical_error(k, ev, t, x1):
    """End the trajectory at t, its last finite state: the step to x1 went non-finite.
    K_BAD_VAR names the first non-finite variable of x1; if all are finite but the
    altitude or speed overflowed, the largest of position and velocity."""
    bad = _first_non_finite(x1)
    if bad < 0:
        big = -1.0
        for j in range(6):
            if abs(x1[j]) > big:
                big, bad = abs(x1[j]), j
    _close_limits(k, t)
    k[K_OUTCOME] = OUT_NUMERICAL_ERROR
    k[K_BAD_VAR] = bad
    _emit(k, ev, EV_NUMERICAL_ERROR, t, bad)


@njit(cache=True)
def _emit(k, ev, code, t, value):
    n = int(k[K_NEV])
    if n < ev.shape[0]:
        ev[n, 0] = code
        ev[n, 1] = t
        ev[n, 2] = value
        k[K_NEV] = n + 1


@njit(cache=True, inline="always")
def _crossed(f0, f1, rising):
    if rising:
        return f0 < 0.0 <= f1
    return f0 > 0.0 >= f1


@njit(cache=True)
def advance(x, a, c, k, p, lnrho, aero, dt, nsteps, ev, w):
    """Advance one trajectory by up to nsteps steps of dt, in place.

    x state, a actuator, c command, k tracker (layout), ev event buffer (m, 3).
    Returns the number of steps taken: fewer than nsteps when the trajectory
    ended (k[K_OUTCOME] set) or the event buffer filled up (drain it, reset
    k[K_NEV], call again). A step whose end state is not finite is not taken:
    the outcome is OUT_NUMERICAL_ERROR, k[K_BAD_VAR] the variable, x and
    k[K_T] stay at the last finite state (a holds the failed step's attitude).
    """
    x0, o0, x1, o1, k0, dx1 = w[W_X0], w[W_O0], w[W_X1], w[W_O1], w[W_K0], w[W_DX1]
    # the derivative and observables at a step's start are the last step's end
    # ones when the attitude did not move: four force evaluations a step, not six.
    # Across calls too (the sim node advances one tick per call): the scratch keeps
    # the last step's attitude and force terms, used only if x is still that step's
    # end and p is unchanged. Reused or recomputed, the numbers are the same.
    memo = w[W_MEMO]
    prev_al, prev_bk, prev_att = math.nan, math.nan, math.nan
    cl, cd, cs, sn = 0.0, 0.0, 1.0, 0.0
    same = memo[0] == 1.0
    pc = w[W_PCOPY:].reshape(-1)  # the rows are contiguous: a view
    for j in range(p.shape[0]):
        if pc[j] != p[j]:
            same = False
            pc[j] = p[j]
    for j in range(NX):
        if x[j] != x1[j]:
            same = False
    if same:
        prev_al, prev_bk, prev_att = memo[1], memo[2], memo[3]
        cl, cd, cs, sn = memo[4], memo[5], memo[6], memo[7]
    memo[0] = 0.0
    for s in range(nsteps):
        if k[K_OUTCOME] != OUT_FLYING or k[K_NEV] >= ev.shape[0]:
            return s
        t0 = k[K_T]
        if k[K_ATTACHED] > 0.0 and (c[C_ATTACHED] < 0.5 or k[K_JETT_PENDING] > 0.0):
            k[K_ATTACHED] = 0.0
            k[K_T_JETTISON] = t0
            _emit(k, ev, EV_JETTISON, t0, 0.0)
        if p[P_BANK_LAW] == 1.0:
            c[C_BANK] = law_bank(x, a[A_ALPHA], k[K_ATTACHED], p, lnrho, aero)
        actuate(a, c, p, dt)
        al, bk, att = a[A_ALPHA], a[A_BANK], k[K_ATTACHED]
        for j in range(NX):
            x0[j] = x[j]
        if al == prev_al and bk == prev_bk and att == prev_att:
            for j in range(NX):
                k0[j] = dx1[j]
            for j in range(o0.shape[0]):
                o0[j] = o1[j]
        else:
            cl, cd = coefficients(al, p, aero)
            cs, sn = math.cos(bk), math.sin(bk)
            deriv_observe(x0, cl, cd, cs, sn, att, p, lnrho, k0, o0)
            prev_al, prev_bk, prev_att = al, bk, att
        _rk4_from_inline(x0, k0, cl, cd, cs, sn, att, p, lnrho, dt, x1, w)
        deriv_observe(x1, cl, cd, cs, sn, att, p, lnrho, dx1, o1)
        # a step that leaves the state non-finite is not taken, and neither are its
        # events: the flight ends at the last finite state (what observe() and sim/state
        # show stay finite)
        if _non_finite(o1, x1):
            _numerical_error(k, ev, t0, x1)
            return s

        # --- terminal events: the earliest one located in the step ends it. Spelled out,
        # one block each: the event's kind must reach `_value` as a constant for numba to
        # fold its branches (from a table like _LIMIT_EVENTS, or through one inlined
        # helper, the step measured 0.435-0.457 us against 0.384 us: bench core)
        entered = k[K_ENTERED] > 0.0
        tau_end = 2.0 * dt
        outcome = OUT_FLYING
        code = -1
        if not entered:
            f0, f1 = _value(F_ALT_EI, o0, p), _value(F_ALT_EI, o1, p)
            if _crossed(f0, f1, False):
                tau = _locate(F_ALT_EI, x0, k0, f0, f1, dt, cl, cd, cs, sn, att, p, lnrho, w)
                k[K_ENTERED] = 1.0
                _emit(k, ev, EV_ENTRY_INTERFACE, t0 + tau, o1[O_SPEED])
        if entered:
            f0, f1 = _value(F_ALT_EI, o0, p), _value(F_ALT_EI, o1, p)
            if _crossed(f0, f1, True):
                tau = _locate(F_ALT_EI, x0, k0, f0, f1, dt, cl, cd, cs, sn, att, p, lnrho, w)
                if tau < tau_end:
                    tau_end, outcome, code = tau, OUT_SKIPPED_OUT, EV_SKIP_OUT
            if p[P_H_END] > 0.0:
                f0, f1 = _value(F_ALT_END, o0, p), _value(F_ALT_END, o1, p)
                if _crossed(f0, f1, False):
                    tau = _locate(F_ALT_END, x0, k0, f0, f1, dt, cl, cd, cs, sn, att, p, lnrho, w)
                    if tau < tau_end:
                        tau_end, outcome, code = tau, OUT_LANDED, EV_END_OF_ENTRY
            if p[P_V_END] > 0.0:
                f0, f1 = _value(F_SPEED_END, o0, p), _value(F_SPEED_END, o1, p)
                if _crossed(f0, f1, False):
                    tau = _locate(F_SPEED_END, x0, k0, f0, f1, dt, cl, cd, cs, sn, att, p, lnrho, w)
                    if tau < tau_end:
                        tau_end, outcome, code = tau, OUT_LANDED, EV_END_OF_ENTRY
        f0, f1 = _value(F_ALT_GROUND, o0, p), _value(F_ALT_GROUND, o1, p)
        if _crossed(f0, f1, False):
            tau = _locate(F_ALT_GROUND, x0, k0, f0, f1, dt, cl, cd, cs, sn, att, p, lnrho, w)
            if tau < tau_end:
                tau_end, outcome, code = tau, OUT_GROUND_IMPACT, EV_GROUND_IMPACT
        reflown = outcome != OUT_FLYING
        if reflown:
            _rk4_from(x0, k0, cl, cd, cs, sn, att, p, lnrho, tau_end, x1, w)
            observe_held(x1, cl, cd, cs, sn, att, p, lnrho, o1)
        h = tau_end if outcome != OUT_FLYING else dt
        t_stop = t0 + h

        # --- logged events inside [t0, t_stop]
        if entered:
            for kind, slot, code0, lim in _LIMIT_EVENTS:
                if p[lim] <= 0.0:
                    continue
                f0, f1 = _value(kind, o0, p), _value(kind, o1, p)
                # the interval follows the side of the limit the step starts on: the flight
                # can start over it, and an attitude or drag-body change at the step's
                # start moves the load across it with no crossing inside a step
                if f0 > 0.0 and k[slot] == 0.0:
                    k[slot], k[slot + 1] = 1.0, t0
                    _emit(k, ev, code0, t0, p[lim])
                elif f0 < 0.0 and k[slot] != 0.0:
                    _emit(k, ev, code0 + 1, t0, _close_interval(k, slot, t0))
                if _crossed(f0, f1, True) or _crossed(f0, f1, False):
                    tau = _locate(kind, x0, k0, f0, f1, h, cl, cd, cs, sn, att, p, lnrho, w)
                    if k[slot] == 0.0:
                        k[slot], k[slot + 1] = 1.0, t0 + tau
                        _emit(k, ev, code0, t0 + tau, p[lim])
                    else:
                        _emit(k, ev, code0 + 1, t0 + tau, _close_interval(k, slot, t0 + tau))
            if k[K_DIP_FOUND] == 0.0:
                f0, f1 = _value(F_VR, o0, p), _value(F_VR, o1, p)
                if _crossed(f0, f1, True):
                    tau = _locate(F_VR, x0, k0, f0, f1, h, cl, cd, cs, sn, att, p, lnrho, w)
                    k[K_DIP_FOUND], k[K_T_DIP], k[K_DIP_ALT] = 1.0, t0 + tau, w[W_OS][O_ALT]
                    _emit(k, ev, EV_FIRST_DIP, t0 + tau, w[W_OS][O_ALT])
            # climbing in the atmosphere (after a dip, or from a state past it): how high
            # the arc comes back up
            if o1[O_VR] > 0.0 and o1[O_ALT] > k[K_APOGEE_ALT]:
                k[K_APOGEE_ALT] = o1[O_ALT]
            mode = p[P_JETTISON_MODE]
            if (
                (mode == JETTISON_MATCH_POINT or mode == JETTISON_GLIDE_MATCH)
                and att > 0.0
                and k[K_JETT_PENDING] == 0.0
            ):
                f0, f1 = _value(F_LIFT, o0, p), _value(F_LIFT, o1, p)
                if _crossed(f0, f1, mode == JETTISON_MATCH_POINT):
                    tau = _locate(F_LIFT, x0, k0, f0, f1, h, cl, cd, cs, sn, att, p, lnrho, w)
                    k[K_JETT_PENDING] = 1.0
                    k[K_MATCH_ALT], k[K_MATCH_SPEED] = w[W_OS][O_ALT], w[W_OS][O_SPEED]
                    k[K_MATCH_VR] = w[W_OS][O_VR]
                    _emit(k, ev, EV_MATCH_POINT, t0 + tau, w[W_OS][O_ALT])
                    if outcome == OUT_FLYING:
                        att = _jettison_in_step(
                            x0, k0, tau, h, t0, cl, cd, cs, sn, att, p, lnrho, k, ev, w
                        )
                        prev_att = att  # dx1, o1 are the clean path's: reusable
                        reflown = True

        # --- commit the step (checked again if the located end or the jettison re-flew it)
        if reflown and _non_finite(o1, x1):
            _numerical_error(k, ev, t0, x1)
            return s
        for j in range(NX):
            x[j] = x1[j]
        k[K_T] = t_stop
        k[K_STEP] += 1.0
        _peaks(k, o1, p, t_stop, dt, h == dt)
        if outcome == OUT_FLYING and 0.0 < p[P_STOP_APOGEE] < k[K_APOGEE_ALT]:
            outcome, code = OUT_SKIPPED_OUT, EV_SKIP_OUT
        if outcome != OUT_FLYING:
            _close_limits(k, t_stop)
            k[K_OUTCOME] = outcome
            _emit(k, ev, code, t_stop, o1[O_SPEED])
            return s + 1
        if p[P_T_MAX] > 0.0 and k[K_T] >= p[P_T_MAX]:
            _close_limits(k, t_stop)
            k[K_OUTCOME] = OUT_TIMEOUT
            _emit(k, ev, EV_TIMEOUT, t_stop, 0.0)
            return s + 1
        memo[0], memo[1], memo[2], memo[3] = 1.0, al, bk, att
        memo[4], memo[5], memo[6], memo[7] = cl, cd, cs, sn
    return nsteps


@njit(cache=True)
def _jettison_in_step(x0, k0, tau, h, t0, cl, cd, cs, sn, att, p, lnrho, k, ev, w):
    """The drag body goes at the match point located at t0 + tau, not at the next
    step: the step is re-flown as [0, tau] with the body (the located sub-step) and
    [tau, h] without, into x1, dx1, o1 (w rows W_X1, W_DX1, W_O1); returns the new flag (0).

    Left to the next step, the body would be carried up to one step too long: at the
    guidance step (2 s) that moves the UTIA landing by up to 35 km. The events of
    the step are found on the path with the body; the load drops at the jettison
    (the body's drag goes), so an over-limit interval still open is closed there,
    and one the clean path would open in the rest of the step is opened there
    (to within the rest of the step)."""
    xm, om, km, x1, o1, dx1 = w[W_XS], w[W_OS], w[W_K1], w[W_X1], w[W_O1], w[W_DX1]
    t_j = t0 + tau
    if om[O_LOAD] > k[K_PEAK_LOAD]:  # the located state, body on
        k[K_PEAK_LOAD], k[K_T_PEAK_LOAD] = om[O_LOAD], t_j
    _rk4_from(x0, k0, cl, cd, cs, sn, att, p, lnrho, tau, xm, w)
    k[K_ATTACHED] = 0.0
    k[K_T_JETTISON] = t_j
    _emit(k, ev, EV_JETTISON, t_j, 0.0)
    deriv_observe_held(xm, cl, cd, cs, sn, 0.0, p, lnrho, km, om)
    _rk4_from(xm, km, cl, cd, cs, sn, 0.0, p, lnrho, h - tau, x1, w)
    deriv_observe_held(x1, cl, cd, cs, sn, 0.0, p, lnrho, dx1, o1)
    for kind, slot, code0, lim in _LIMIT_EVENTS:
        if p[lim] > 0.0 and k[K_ENTERED] > 0.0:
            over = _value(kind, o1, p) >= 0.0
            if over and k[slot] == 0.0:
                k[slot], k[slot + 1] = 1.0, t_j
                _emit(k, ev, code0, t_j, p[lim])
            elif not over and k[slot] != 0.0:
                _emit(k, ev, code0 + 1, t_j, _close_interval(k, slot, t_j))
    return 0.0


@njit(cache=True)
def _close_interval(k, slot, t):
    """End the over-limit interval of tracker slot (K_LOAD_OVER or K_HEAT_OVER,
    followed by its start time, total and longest) at t; returns its length."""
    d = t - k[slot + 1]
    k[slot] = 0.0
    k[slot + 2] += d
    k[slot + 3] = max(k[slot + 3], d)
    return d


@njit(cache=True)
def _close_limits(k, t):
    for slot in (K_LOAD_OVER, K_HEAT_OVER):
        if k[slot] > 0.0:
            _close_interval(k, slot, t)


@njit(cache=True)
def _peaks(k, o, p, t, dt, even):
    """Running peaks; the load peak refined by a parabola through the last three
    samples when they are evenly spaced (not on a trajectory's shortened last step)."""
    y0, y1, y2 = k[K_LOAD_PREV2], k[K_LOAD_PREV1], o[O_LOAD]
    if y2 > k[K_PEAK_LOAD]:
        k[K_PEAK_LOAD], k[K_T_PEAK_LOAD] = y2, t
    if even and y1 >= y0 and y1 > y2 and y1 > 0.0:
        den = y0 - 2.0 * y1 + y2
        if den < 0.0:
            d = 0.5 * (y0 - y2) / den
            peak = y1 - 0.25 * (y0 - y2) * d
            if peak >= k[K_PEAK_LOAD]:
                k[K_PEAK_LOAD], k[K_T_PEAK_LOAD] = peak, t - dt + d * dt
    k[K_LOAD_PREV2], k[K_LOAD_PREV1] = y1, y2
    if o[O_Q] > k[K_PEAK_Q]:
        k[K_PEAK_Q], k[K_T_PEAK_Q] = o[O_Q], t
    # T_rad grows with q alone: its peak is the peak heat rate's
    k[K_PEAK_TRAD] = radiation_equilibrium_temp(k[K_PEAK_Q], p)
    k[K_PEAK_TS] = max(k[K_PEAK_TS], o[O_TS])


@njit(cache=True)
def propagate_batch(X, A, C, K, P, lnrho, aero, dt, max_steps):
    """Fly every trajectory of the batch to its end (or max_steps), in place.

    X (N, NX), A (N, NA), C (N, NC), K (N, NK), P (N, NP). Events are not
    kept (the trackers hold what they imply); returns the steps taken per row.
    """
    n = X.shape[0]
    steps = np.zeros(n, dtype=np.int64)
    w = np.empty(SCRATCH_SHAPE)
    ev = np.empty((16, 3))
    for i in range(n):
        done = 0
        while done < max_steps and K[i, K_OUTCOME] == OUT_FLYING:
            K[i, K_NEV] = 0.0
            done += advance(X[i], A[i], C[i], K[i], P[i], lnrho, aero, dt, max_steps - done, ev, w)
        steps[i] = done
    return steps


@njit(cache=True, parallel=True)
def propagate_batch_threads(X, A, C, K, P, lnrho, aero, dt, max_steps):
    """`propagate_batch` with the rows shared among numba's threads (numba.set_num_threads):
    the same numbers row by row, each row on its own scratch (zeroed: no memo carries
    over from another row). For the commands that may use the free cores; the nodes
    keep one thread, beside the sim."""
    n = X.shape[0]
    steps = np.zeros(n, dtype=np.int64)
    for i in prange(n):
        w = np.zeros(SCRATCH_SHAPE)
        ev = np.empty((16, 3))
        done = 0
        while done < max_steps and K[i, K_OUTCOME] == OUT_FLYING:
            K[i, K_NEV] = 0.0
            done += advance(X[i], A[i], C[i], K[i], P[i], lnrho, aero, dt, max_steps - done, ev, w)
        steps[i] = done
    return steps


def fly_rows(model, rows, dt, max_steps=10**8, params=None):
    """Fly start rows [(x, a, c, k), ...] of one model to their ends.

    params: an optional (N, NP) array (e.g. per-row dispersions); default the
    model's. Returns (X, A, K) final states, actuators and trackers.
    """
    X = np.array([r[0] for r in rows], dtype=float)
    A = np.array([r[1] for r in rows], dtype=float)
    C = np.array([r[2] for r in rows], dtype=float)
    K = np.array([r[3] for r in rows], dtype=float)
    P = params if params is not None else np.tile(model.params(), (len(rows), 1))
    propagate_batch(X, A, C, K, P, model.lnrho, model.aero, dt, max_steps)
    return X, A, K
