"""Physics kernel benchmark: the compiled RK4 + events against scipy, in one run.

What is measured, on the preset `etkin-glider-earth` (the lecture's glider,
circular speed, -3 deg at the entry interface, flown to the end of entry at
100,000 ft), and why:

1. A 256-trajectory batch (16 alpha x 16 bank trims) to the end of entry with
   `propagate_batch` at the guidance step (GUIDANCE_DT_S, 2 s), single core. This is what
   one guidance predictor cycle costs; target < 0.1 s. Same-run baseline:
   scipy's RK45 flying the same 256 trims.
2. One trajectory to the end of entry, same kernel, at the guidance step
   and dt = 0.01 s (the sim node's default step).
3. The cost of one RK4 step (with the actuator, the observables and every
   event check) of one vehicle: inside the compiled loop (`advance` with a
   large nsteps) and per call from Python (`advance` with nsteps = 1, as the
   sim node's tick does, call overhead included). Target: about 2 us, the
   JSBSim C++ step measured on this machine.
4. The baselines: scipy.integrate.solve_ivp on the same equations,
   attitude held constant (which is what the kernel's actuator does when the
   command is the initial trim), from the same state to the same terminal
   event (altitude = end of entry), RK45 at rtol 1e-8 and DOP853 at rtol
   1e-10, with two right-hand sides:
   a. pure-Python rhs, same source: the target (>= 50x scipy per
      trajectory) is against scipy on the equations as a user would
      otherwise write them, in plain Python. Not a second copy of the
      physics: `bench.scipy_pure` runs in a subprocess with
      NUMBA_DISABLE_JIT=1, so the very same `simnode.physics` source runs
      uncompiled, through the same `solve_scipy` as (b). Timed once, and
      repeated only when under 1 s. Its landing points are compared with
      our RK4's and with (b)'s (same equations: should agree to round-off).
   b. scipy + our compiled rhs: the compiled `dynamics.deriv` through a
      small Python rhs(t, x). What is left is scipy's own per-step overhead;
      the ratios are shown, with no target.
   Reported: scipy time / our time per trajectory, and the landing-point
   distance of each solution from DOP853's (compiled rhs), so that the speed
   ratio is read at equal (or known) accuracy. DOP853 itself is checked
   against DOP853 at rtol 1e-13. The target is read at the guidance step,
   whose landing is closer to DOP853's than RK45's at rtol 1e-8 is; at the sim
   node's 0.01 s (real time, 1000x more accurate) the ratios are shown only.
   The pure-Python timing is bimodal between processes (12 or 18 ms for RK45
   here): the lower mode is the stricter baseline.
5. `propagate_batch` for N = 1, 16, 256, 1024 trims: time per step and per
   trajectory, to show that the batch costs N single trajectories (no
   per-trajectory overhead, no cache effects).

Timings are the best of several repeats after a warm-up (numba compile or
cache load); the machine is shared and noisy, so the ratios between rows of
the same run are what to compare between runs, not the seconds.
"""

from __future__ import annotations

import collections
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from bench.common import Row, best_of, machine_line, print_table
from simnode.physics.dynamics import deriv
from simnode.physics.frames import great_circle_m, to_flight
from simnode.physics.integrate import GUIDANCE_DT_S, SCRATCH_SHAPE, advance, propagate_batch
from simnode.physics.layout import (
    A_ALPHA,
    A_ALPHA_RATE,
    A_BANK,
    A_BANK_RATE,
    K_ATTACHED,
    K_NEV,
    K_OUTCOME,
    K_T,
    OUT_FLYING,
    OUT_LANDED,
    OUT_SKIPPED_OUT,
    OUTCOME_NAMES,
    P_RADIUS,
)
from simnode.scenario import load

SCENARIO = "etkin-glider-earth"
DT_GUIDANCE = GUIDANCE_DT_S
DT_SIM = 0.01
MAX_STEPS = 10**8
ALPHA_DEG = (20.0, 90.0)
BANK_DEG = (-60.0, 60.0)

BATCH_TARGET_S = 0.1
STEP_TARGET_US = 2.0  # JSBSim C++ step, measured on this machine
SPEEDUP_TARGET = 50.0
PER_CALL_STEPS = 50_000  # 500 s of flight at 0.01 s: inside the entry (~834 s)

# solve_ivp tolerances; state = r (m), v (m/s), heat load (J/m^2), heat-sink T (K)
RK45_RTOL, DOP853_RTOL, REF_RTOL = 1e-8, 1e-10, 1e-13


def _atol(pos_m):
    return np.array([pos_m] * 3 + [pos_m * 1e-3] * 3 + [pos_m * 1e3, pos_m * 1e-3])


class Problem:
    """The scenario packed for the kernels, and batches of trims built from it."""

    def __init__(self):
        self.sc = load(SCENARIO)
        self.model = self.sc.model
        self.p = self.model.params()
        self.lnrho = self.model.lnrho
        self.aero = self.model.aero
        self.radius = self.p[P_RADIUS]
        self.end_alt = self.model.end_alt_m

    def single(self):
        """Rows (1, n) for the scenario's own trim."""
        x, a, c, k = self.sc.initial()
        return tuple(np.array([v]) for v in (x, a, c, k)) + (np.array([self.p]),)

    def grid(self, n_alpha, n_bank):
        """Rows for n_alpha x n_bank trims over ALPHA_DEG x BANK_DEG."""
        s = self.sc.start
        rows = [
            self.model.initial(
                s.alt_m, s.lat_deg, s.lon_deg, s.speed_mps, s.fpa_deg, s.heading_deg, al, bk
            )
            for al in np.linspace(*ALPHA_DEG, n_alpha)
            for bk in np.linspace(*BANK_DEG, n_bank)
        ]
        X, A, C, K = (np.array([r[i] for r in rows]) for i in range(4))
        return X, A, C, K, np.tile(self.p, (len(rows), 1))

    def run_batch(self, X, A, C, K, P, dt):
        return propagate_batch(X, A, C, K, P, self.lnrho, self.aero, dt, MAX_STEPS)

    def landing(self, x):
        """(lat_deg, lon_deg, alt_m) of state x."""
        alt, lat, lon = to_flight(x, self.radius)[:3]
        return math.degrees(lat), math.degrees(lon), alt

    def distance_m(self, x1, x2):
        la1, lo1, _ = self.landing(x1)
        la2, lo2, _ = self.landing(x2)
        return float(great_circle_m(la1, lo1, la2, lo2, self.radius))


def _copies(rows):
    return lambda: tuple(r.copy() for r in rows)


def solve_scipy(pb, x0, alpha, bank, attached, method, rtol, atol):
    """solve_ivp from x0 to the end of entry (or skip-out) with the attitude held."""
    p, lnrho, aero, radius = pb.p, pb.lnrho, pb.aero, pb.radius

    def rhs(t, x):
        dx = np.empty(8)
        deriv(x, alpha, bank, attached, p, lnrho, aero, dx)
        return dx

    def end_of_entry(t, x):
        return to_flight(x, radius)[0] - pb.end_alt

    end_of_entry.terminal, end_of_entry.direction = True, -1.0

    ei_alt = pb.model.ei_alt_m

    def skip_out(t, x):
        return to_flight(x, radius)[0] - ei_alt

    skip_out.terminal, skip_out.direction = True, 1.0

    sol = solve_ivp(
        rhs,
        (0.0, pb.model.t_max_s),
        x0,
        method=method,
        rtol=rtol,
        atol=atol,
        events=(end_of_entry, skip_out),
    )
    return sol


def scipy_pure_python(timeout_s=120.0):
    """The JSON of `python -m bench.scipy_pure` run with NUMBA_DISABLE_JIT=1 (see there)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-m", "bench.scipy_pure"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"bench.scipy_pure failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _scipy_end(sol):
    """(outcome, t_end, x_end) of a solve_ivp result."""
    if sol.status == 1 and len(sol.t_events[0]):
        return OUT_LANDED, sol.t_events[0][0], sol.y_events[0][0]
    if sol.status == 1 and len(sol.t_events[1]):
        return OUT_SKIPPED_OUT, sol.t_events[1][0], sol.y_events[1][0]
    return -1, sol.t[-1], sol.y[:, -1]


def main() -> None:
    print(machine_line())
    pb = Problem()
    # sections, printed in this order whatever order they are measured in
    sec = {
        name: []
        for name in ("warm", "batch", "single", "step", "pure", "scipy", "landing", "scale")
    }
    notes: list[str] = []

    def add(section, *row):
        sec[section].append(Row(*row))

    # ---- warm-up: numba compile (or load from its cache) of everything timed
    t0 = time.perf_counter()
    pb.run_batch(*pb.single(), DT_GUIDANCE)
    x, a, c, k = pb.sc.initial()
    ev, w = np.zeros((64, 3)), np.empty(SCRATCH_SHAPE)
    advance(x, a, c, k, pb.p, pb.lnrho, pb.aero, DT_SIM, 1, ev, w)
    deriv(x, 0.0, 0.0, 0.0, pb.p, pb.lnrho, pb.aero, np.empty(8))
    to_flight(x, pb.radius)
    add(
        "warm",
        "warm-up: numba compile / cache load",
        time.perf_counter() - t0,
        "s",
        "first calls, in no timing below",
    )

    # ---- 2. one trajectory, the scenario's trim, dt 1 s and 0.01 s
    a_init = pb.sc.initial()[1]
    single = {}
    for dt, reps in ((DT_GUIDANCE, 7), (DT_SIM, 5)):
        best, (steps, (X, A, K)), _ = best_of(
            lambda X, A, C, K, P: (pb.run_batch(X, A, C, K, P, dt), (X, A, K)),
            _copies(pb.single()),
            repeats=reps,
        )
        if not (
            A[0, A_ALPHA] == a_init[A_ALPHA]
            and A[0, A_BANK] == a_init[A_BANK]
            and A[0, A_ALPHA_RATE] == 0.0
            and A[0, A_BANK_RATE] == 0.0
        ):
            notes.append(
                f"dt {dt:g}: the actuator moved the attitude, so the scipy baseline "
                "(attitude held) is not the same problem"
            )
        single[dt] = dict(
            t=best,
            steps=int(steps[0]),
            x=X[0].copy(),
            t_end=K[0, K_T],
            outcome=OUTCOME_NAMES[int(K[0, K_OUTCOME])],
        )
    s1, s2 = single[DT_GUIDANCE], single[DT_SIM]
    for name, s in ((f"dt {DT_GUIDANCE:g} s", s1), ("dt 0.01 s", s2)):
        add(
            "single",
            f"1 trajectory, RK4 {name}",
            s["t"] * 1e3,
            "ms",
            f"{s['steps']} steps, {s['t'] / s['steps'] * 1e6:.3g} us/step",
        )

    # ---- 4. scipy on the same equations, from the same state to the same end
    x0, a0, _, k0 = pb.sc.initial()
    att = (a0[A_ALPHA], a0[A_BANK], k0[K_ATTACHED])
    sp = {}
    for name, method, rtol, pos_atol, reps in (
        ("RK45", "RK45", RK45_RTOL, 1e-3, 5),
        ("DOP853", "DOP853", DOP853_RTOL, 1e-5, 5),
        ("ref", "DOP853", REF_RTOL, 1e-8, 1),
    ):
        best, sol, _ = best_of(
            lambda: solve_scipy(pb, x0, *att, method, rtol, _atol(pos_atol)), repeats=reps
        )
        outcome, t_end, x_end = _scipy_end(sol)
        sp[name] = dict(
            t=best,
            steps=len(sol.t) - 1,
            nfev=sol.nfev,
            x=x_end,
            t_end=t_end,
            outcome=OUTCOME_NAMES[outcome] if outcome >= 0 else sol.message,
        )
    rk45, dop, ref = sp["RK45"], sp["DOP853"], sp["ref"]
    for name, rtol, s in (("RK45", RK45_RTOL, rk45), ("DOP853", DOP853_RTOL, dop)):
        add(
            "scipy",
            f"1 trajectory, scipy {name} rtol {rtol:g} (scipy + our compiled rhs)",
            s["t"] * 1e3,
            "ms",
            f"{s['steps']} steps, {s['nfev']} rhs calls",
        )
    # no target on these rows: the target is against scipy on the equations in Python
    # (4a); with our compiled rhs, what is left is scipy's own per-step overhead
    for oname, o in ((f"dt {DT_GUIDANCE:g} s", s1), ("dt 0.01 s", s2)):
        for sname, s in (("RK45", rk45), ("DOP853", dop)):
            add(
                "scipy",
                f"speed-up vs scipy + our compiled rhs {sname} / RK4 {oname}",
                s["t"] / o["t"],
                "x",
                f"{s['t'] * 1e3:.3g} ms / {o['t'] * 1e3:.3g} ms",
            )

    # ---- 4a. the same, pure-Python rhs (same source, NUMBA_DISABLE_JIT=1 subprocess)
    t0 = time.perf_counter()
    pj = scipy_pure_python()
    t_sub = time.perf_counter() - t0
    if not pj["jit_disabled"]:
        notes.append(f"pure-Python scipy: deriv is a {pj['rhs_type']}, the JIT was NOT disabled")
    for sname, rtol in (("RK45", RK45_RTOL), ("DOP853", DOP853_RTOL)):
        s, c = pj[sname], sp[sname]
        s["x"] = np.array(s["x"])
        add(
            "pure",
            f"1 trajectory, scipy {sname} rtol {rtol:g} (pure-Python rhs, same source)",
            s["t"] * 1e3,
            "ms",
            f"{s['steps']} steps, {s['nfev']} rhs calls; {s['t'] / c['t']:.3g}x compiled rhs; "
            f"best of {len(s['times'])}",
        )
    # the target is read at the step a trajectory is predicted with (its landing is
    # closer to DOP853's than RK45's is: see "landing diff"); the sim node's 0.01 s is
    # for real time, 1000x more accurate than needed for a prediction: shown, no target
    for oname, o, target in ((f"dt {DT_GUIDANCE:g} s", s1, True), ("dt 0.01 s", s2, False)):
        for sname in ("RK45", "DOP853"):
            s = pj[sname]
            r = s["t"] / o["t"]
            add(
                "pure",
                f"speed-up vs pure-Python scipy {sname} / RK4 {oname}",
                r,
                "x",
                f"{s['t'] * 1e3:.3g} ms / {o['t'] * 1e3:.3g} ms",
                *((f">= {SPEEDUP_TARGET:g}x", r >= SPEEDUP_TARGET) if target else ()),
            )
    for sname in ("RK45", "DOP853"):
        s = pj[sname]
        for oname, o in ((f"RK4 dt {DT_GUIDANCE:g} s", s1), ("RK4 dt 0.01 s", s2)):
            add(
                "pure",
                f"landing diff {oname} vs pure-Python scipy {sname}",
                pb.distance_m(o["x"], s["x"]),
                "m",
                f"end time diff {(o['t_end'] - s['t_end']) * 1e6:+.3g} us",
            )
        add(
            "pure",
            f"landing diff pure-Python vs compiled-rhs scipy {sname}",
            pb.distance_m(s["x"], sp[sname]["x"]),
            "m",
            f"same equations; {s['nfev']} vs {sp[sname]['nfev']} rhs calls",
        )
    notes.append(
        f"pure-Python scipy: `python -m bench.scipy_pure` with NUMBA_DISABLE_JIT=1 "
        f"(deriv is a plain {pj['rhs_type']}), same solve_scipy, tolerances and events; "
        f"subprocess took {t_sub:.2g} s incl. imports"
    )

    # landing points against DOP853's: the accuracy at which to read the speed-ups
    d_rk45 = pb.distance_m(rk45["x"], dop["x"])
    for name, s in ((f"RK4 dt {DT_GUIDANCE:g} s", s1), ("RK4 dt 0.01 s", s2)):
        d = pb.distance_m(s["x"], dop["x"])
        add(
            "landing",
            f"landing diff {name} vs DOP853",
            d,
            "m",
            f"end time diff {(s['t_end'] - dop['t_end']) * 1e6:+.3g} us",
            f"<= RK45's ({d_rk45:.3g} m)",
            d <= d_rk45,
        )
    add(
        "landing",
        "landing diff RK45 vs DOP853",
        d_rk45,
        "m",
        f"end time diff {(rk45['t_end'] - dop['t_end']) * 1e6:+.3g} us",
    )
    add(
        "landing",
        f"landing diff DOP853 vs DOP853 rtol {REF_RTOL:g}",
        pb.distance_m(dop["x"], ref["x"]),
        "m",
        f"check of the reference; took {ref['t'] * 1e3:.3g} ms",
    )
    outcomes = {
        s1["outcome"],
        s2["outcome"],
        rk45["outcome"],
        dop["outcome"],
        ref["outcome"],
        pj["RK45"]["outcome"],
        pj["DOP853"]["outcome"],
    }
    if outcomes != {"landed"}:
        notes.append(f"single-trajectory outcomes differ or are not 'landed': {outcomes}")

    # ---- 3. one RK4 step: inside the compiled loop, and per call from Python
    def in_loop(x, a, c, k):
        n = 0
        while k[K_OUTCOME] == OUT_FLYING and n < MAX_STEPS:
            k[K_NEV] = 0.0
            n += advance(x, a, c, k, pb.p, pb.lnrho, pb.aero, DT_SIM, MAX_STEPS - n, ev, w)
        return n

    best, n_loop, _ = best_of(in_loop, pb.sc.initial, repeats=5)
    step_loop = best / n_loop
    rk45_step = rk45["t"] / rk45["steps"]
    step_target = f"<= {STEP_TARGET_US:g} us (JSBSim C++)"
    add(
        "step",
        f"RK4 step in compiled loop (advance, {n_loop} steps)",
        step_loop * 1e6,
        "us",
        f"scipy+compiled-rhs RK45 step {rk45_step * 1e6:.3g} us = {rk45_step / step_loop:.3g}x",
        step_target,
        step_loop * 1e6 <= STEP_TARGET_US,
    )

    def per_call(x, a, c, k):
        for _ in range(PER_CALL_STEPS):
            k[K_NEV] = 0.0
            advance(x, a, c, k, pb.p, pb.lnrho, pb.aero, DT_SIM, 1, ev, w)
        return k

    best, k_end, _ = best_of(per_call, pb.sc.initial, repeats=3)
    if k_end[K_OUTCOME] != OUT_FLYING:
        notes.append("per-call loop: the trajectory ended inside it, the per-call figure is low")
    step_call = best / PER_CALL_STEPS
    add(
        "step",
        f"RK4 step per Python call (advance, nsteps=1, {PER_CALL_STEPS} calls)",
        step_call * 1e6,
        "us",
        f"{step_call / step_loop:.3g}x the in-loop step",
        step_target,
        step_call * 1e6 <= STEP_TARGET_US,
    )

    # ---- 1. the 256-trim batch at dt 1 s, and scipy RK45 on the same trims (1 pass)
    g256 = pb.grid(16, 16)
    best256, (steps256, K256), _ = best_of(
        lambda X, A, C, K, P: (pb.run_batch(X, A, C, K, P, DT_GUIDANCE), K),
        _copies(g256),
        repeats=5,
    )
    X0, A0, _, K0, _ = g256
    sp_out = collections.Counter()
    t0 = time.perf_counter()
    for i in range(X0.shape[0]):
        sol = solve_scipy(
            pb,
            X0[i],
            A0[i, A_ALPHA],
            A0[i, A_BANK],
            K0[i, K_ATTACHED],
            "RK45",
            RK45_RTOL,
            _atol(1e-3),
        )
        sp_out[_scipy_end(sol)[0]] += 1
    t_sp256 = time.perf_counter() - t0
    add(
        "batch",
        f"batch 256 trims, RK4 dt {DT_GUIDANCE:g} s, to end of entry",
        best256,
        "s",
        f"scipy+compiled-rhs RK45 same 256: {t_sp256:.3g} s = {t_sp256 / best256:.3g}x",
        f"< {BATCH_TARGET_S:g} s",
        best256 < BATCH_TARGET_S,
    )
    ours_out = collections.Counter(int(o) for o in K256[:, K_OUTCOME])

    def outcomes_text(cnt):
        return ", ".join(
            f"{n} {OUTCOME_NAMES[o] if o >= 0 else 'unfinished'}" for o, n in sorted(cnt.items())
        )

    notes.append(
        f"256 trims alpha {ALPHA_DEG[0]:g}..{ALPHA_DEG[1]:g} deg x bank "
        f"{BANK_DEG[0]:g}..{BANK_DEG[1]:g} deg: ours {outcomes_text(ours_out)}; "
        f"scipy (compiled rhs) {outcomes_text(sp_out)}; "
        f"{int(steps256.sum())} steps in all "
        f"({steps256.min()}..{steps256.max()} per trajectory)"
    )

    # ---- 5. scaling with N, per step (the trims differ in flight length)
    scale = [(1, s1["t"], s1["steps"])]
    for n_side, reps in ((4, 5), (16, None), (32, 3)):
        if reps is None:
            scale.append((256, best256, int(steps256.sum())))
            continue
        b, st, _ = best_of(
            lambda *r: pb.run_batch(*r, DT_GUIDANCE),
            _copies(pb.grid(n_side, n_side)),
            repeats=reps,
            budget_s=4.0,
        )
        scale.append((n_side * n_side, b, int(st.sum())))
    per_step_1 = s1["t"] / s1["steps"]
    for n, t, steps in scale:
        ps = t / steps
        add(
            "scale",
            f"batch N={n}, dt {DT_GUIDANCE:g} s: time per step",
            ps * 1e6,
            "us",
            f"{ps / per_step_1:.3g}x N=1's; {t / n * 1e3:.3g} ms/trajectory",
        )
    notes.append(
        "N=1 is the scenario's trim (alpha 63, bank 0); N=16, 256, 1024 are "
        "4x4, 16x16, 32x32 trim grids, hence per step, not per trajectory"
    )
    notes.append(
        "'scipy + our compiled rhs': the compiled deriv through a Python wrapper; "
        "both baselines: atol r 1e-3 m, "
        "v 1e-6 m/s (RK45), 1e-5 m, 1e-8 m/s (DOP853), 1e-8 m (ref)"
    )

    rows = [r for part in sec.values() for r in part]
    print_table(f"physics: {SCENARIO}, single core, best of repeats", rows, notes)


if __name__ == "__main__":
    main()
