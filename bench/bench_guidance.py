"""Guidance benchmark: the footprint, the command cycle and the dispersed closed loop.

On one core (bench/__init__.py pins numba and BLAS to one thread), best of
repeats; every time is read against a baseline timed in the same run.

1. Footprint: the one the guidance node publishes (`bench.bench_guidance.published`):
   on etkin-glider-earth the grid of constant trims
   (`guidance_node.footprint.footprint`, 9 α × 13 σ = 117 trims plus the
   current one, each flown to the end of entry, then a bisection of every
   valid/invalid grid edge, two more toward a skip-out); on
   lunar-return-capsule, steered in bank only, the reach of its α and |σ|
   with reversals (`footprint.bank_only_footprint`, 73 + 1 trims, its edges
   bisected once). From the scenario's start (trims at rest, as `reentry
   footprint`) and from a mid-flight state (the state the guidance saw
   halfway through the nominal closed-loop run, trims slewing from the live
   attitude, as the guidance node's footprint). Baseline: the raw
   `propagate_batch` of the same grid trims from the same state (rows built
   outside the timing); target <= 1.5x, and the glider's from the start
   < 40 ms. The footprint also flies its edge bisections (a second batch):
   the row says how much of its time is its own kernel calls, grid and
   bisections, timed inside the predictor (`kernel_share`), so that the part
   spent around the kernel stands apart from the part spent flying more
   trajectories. The profile of one footprint and one capsule cycle is
   printed after the table.
2. Command cycle: `steer(predictor, state, destination, start=last)` as the
   guidance node calls it, warm-started from the last cycle's answer.
   a. Every cycle of the nominal closed-loop run (a command every 2 s of sim
      time, the in-process loop of `reentry.montecarlo.fly`): p50, p95
      (target < 10 ms) and max (target < 30 ms) of `Steering.compute_ms`; the
      first cycle (no warm start: footprint + Newton) reported apart.
   b. At the mid-flight state, best of repeats; baseline: the raw kernel on
      the trims steer flies there (the glider's Newton batch of 3: the trim
      and its two finite-difference neighbours; the capsule's bank scan of
      73, bank_only ignoring the warm start).
3. Monte Carlo (`reentry.montecarlo.run`, both modes, wingrove and
   predictor-corrector): dispersed closed-loop runs, a command every 2 s of
   sim time, the sim at 10 Hz (as tests/system/test_guidance_loop.py and
   `make demo`: the rate changes the miss by centimetres), one worker. 100
   runs per mode and scenario do not fit the module's ~60 s (the README has
   that table, from `reentry montecarlo --runs 100`); the run count is in the
   table. Target: p95 miss < 5 km, also over the runs whose destination stays
   inside the true footprint (`montecarlo.destination_inside`). The
   predictor-corrector's command cycle is timed over those runs (p95 of every
   cycle of every run).
   Baselines from the same run: the nominal closed loop (no dispersion), and
   open loop: the same dispersed worlds flown holding the trim the guidance
   recommends at the nominal start (what the dispersions do without
   guidance).
4. Threads: the footprint from the start on 1 and 2 numba threads
   (`reentry footprint --threads`), in a subprocess.
5. Rates in real time: `reentry run SCENARIO --clock realtime --rate-hz 100
   --pilot autopilot` (the sim pinned to one core, guidance and the autopilot
   to the other), watched for ~9 s with guidance at the former rates (2 Hz
   command, 1 Hz footprint) and at the defaults (REALTIME_COMMAND_RATE_HZ and
   REALTIME_FOOTPRINT_RATE_HZ of contract.messages): the sim's tick jitter
   p99 of each ~1 s sim/status window, their median (target < 1 ms at the
   defaults, the TickClock's target of bench_bus) and the worst, and the
   rates guidance kept
   (messages over the span of their arrivals).
"""

from __future__ import annotations

import cProfile
import io
import json
import os
import pstats
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

from bench.common import Row, best_of, machine_line, print_table
from contract import bus
from contract import messages as M
from guidance_node import predictor as predictor_mod
from guidance_node.footprint import bank_only_footprint, footprint
from guidance_node.predictor import Predictor, current_trim, initial_state
from guidance_node.reach import BANK_ONLY_LEVELS, vehicle_footprint
from guidance_node.steering import H_ALPHA_DEG, H_BANK_DEG, auto_mode, steer
from reentry import montecarlo as mc
from reentry.warm import warm
from simnode.physics.integrate import propagate_batch
from simnode.physics.layout import K_T
from simnode.scenario import load
from simnode.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("etkin-glider-earth", "lunar-return-capsule")
FOOTPRINT_RATIO_TARGET = 1.5  # the footprint over the raw batch of its grid's trims
GLIDER_FOOTPRINT_TARGET_MS = 40.0
CYCLE_TARGET_MS = 10.0  # p95
CYCLE_MAX_TARGET_MS = 30.0
CLOCK_P99_TARGET_MS = 1.0  # the sim's tick jitter (bench_bus)
MISS_TARGET_M = mc.TARGET_MISS_M
MC_RATE_HZ = 10.0
MC_PERIOD_S = 2.0
MC_SEED = 0
MC_RUNS = {"etkin-glider-earth": 6, "lunar-return-capsule": 8}
MC_MODES = ("wingrove", "predictor-corrector")


def published(pred: Predictor, state, dest, refine: int = 1):
    """The footprint the guidance node publishes, without the recommendation that sets
    its 'inside' (`reach.vehicle_footprint` runs both): the grid of constant trims, or a
    bank-only vehicle's reach."""
    if auto_mode(pred.vehicle) == "bank_only":
        return bank_only_footprint(
            pred, state, destination=dest, n_bank=BANK_ONLY_LEVELS, refine=refine
        )
    return footprint(pred, state, destination=dest, refine=refine)


def raw_kernel(pred: Predictor, state, trims, slew):
    """(best s, rows) of propagate_batch alone on the trims from the state."""
    rows = pred.start_rows(state, trims, slew)
    t_start = float(rows[3][0, K_T])
    max_steps = int(max(0.0, pred.model.t_max_s - t_start) / pred.dt_s) + 10
    best, _, _ = best_of(
        lambda X, A, C, K, P: propagate_batch(
            X, A, C, K, P, pred.lnrho, pred.aero, pred.dt_s, max_steps
        ),
        lambda: tuple(r.copy() for r in rows),
        repeats=7,
        budget_s=2.0,
    )
    return best, len(rows[0])


def kernel_share(fn, repeats: int = 7) -> tuple[float, float]:
    """(best s of fn(), the kernel's seconds in that call): `propagate_batch` timed
    inside the predictor for the bench alone, so that the kernel time of every batch a
    footprint flies (the grid and its edge bisections) is counted apart from the work
    around it."""
    spent = [0.0]

    def timed(*a):
        t0 = time.perf_counter()
        out = kernel(*a)
        spent[0] += time.perf_counter() - t0
        return out

    kernel = predictor_mod.propagate_batch
    predictor_mod.propagate_batch = timed
    try:
        best = (float("inf"), 0.0)
        for _ in range(repeats):
            spent[0] = 0.0
            t0 = time.perf_counter()
            fn()
            best = min(best, (time.perf_counter() - t0, spent[0]))
    finally:
        predictor_mod.propagate_batch = kernel
    return best


THREADS_PROBE = r"""
import json, sys, time
from guidance_node import predictor as predictor_mod
from guidance_node.footprint import bank_only_footprint, footprint
from guidance_node.predictor import Predictor
from simnode.scenario import load
out = {}
for name in sys.argv[1:]:
    sc = load(name)
    for threads in (1, 2):
        pr = Predictor(sc, threads=threads)
        t0 = time.perf_counter()
        footprint(pr)
        first = time.perf_counter() - t0
        best = float("inf")
        for _ in range(7):
            t0 = time.perf_counter()
            footprint(pr)
            best = min(best, time.perf_counter() - t0)
        out[f"{name} {threads}"] = {"best_s": best, "first_s": first}
print(json.dumps(out))
"""


def threads_rows(names) -> dict:
    """The footprint from the start on 1 and 2 numba threads, in a subprocess (bench/
    holds this process to one thread): best of 7, and the first call (which compiles
    the threaded batch once, into the cache)."""
    env = dict(os.environ, NUMBA_NUM_THREADS="2")
    r = subprocess.run(
        [sys.executable, "-c", THREADS_PROBE, *names],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-800:])
    return json.loads(r.stdout.strip().splitlines()[-1])


RATES = (  # (label, command Hz, footprint Hz)
    ("before: 2 Hz command, 1 Hz footprint", 2.0, 1.0),
    ("after: the defaults", M.REALTIME_COMMAND_RATE_HZ, M.REALTIME_FOOTPRINT_RATE_HZ),
)
RATES_SIM_HZ, RATES_RUN_S, RATES_SKIP_S = 100.0, 9.0, 2.0


def rates_run(name: str, command_hz: float, footprint_hz: float) -> dict:
    """`reentry run NAME --clock realtime --rate-hz 100 --pilot autopilot` at the given
    guidance rates (the sim pinned to one core, guidance and the autopilot to the other,
    as `run` does), watched from this process for RATES_RUN_S: the sim's jitter p99 of
    every full sim/status window after the first RATES_SKIP_S, and the rates guidance
    kept (messages over the same span)."""
    session = f"bg{uuid.uuid4().hex[:8]}"
    ep, mine = bus.free_tcp_endpoint(), bus.free_tcp_endpoint()
    cmd = [sys.executable, "-m", "reentry.cli", "run", name, "--clock", "realtime"]
    cmd += ["--rate-hz", f"{RATES_SIM_HZ:g}", "--pilot", "autopilot", "--session", session]
    cmd += ["--listen", ep, "--wait-for", "observer", "--connect", mine]
    cmd += ["--command-rate-hz", f"{command_hz:g}", "--footprint-rate-hz", f"{footprint_hz:g}"]
    got = {"sim/status": [], "guidance/command": [], "guidance/footprint": []}
    z = bus.open_session([mine], [ep])
    subs = [
        z.declare_subscriber(
            M.TOPICS[t].key(session),
            lambda s, t=t: got[t].append((time.monotonic(), s.payload.to_bytes())),
        )
        for t in got
    ]
    token = z.liveliness().declare_token(M.alive_key(session, "observer", "bench"))
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 90
        while not got["guidance/footprint"] and time.monotonic() < deadline:
            time.sleep(0.05)
        if not got["guidance/footprint"]:
            raise RuntimeError(f"{name}: no guidance/footprint in 90 s")
        t0 = time.monotonic() + RATES_SKIP_S
        time.sleep(RATES_SKIP_S + RATES_RUN_S)
        t1 = time.monotonic()
    finally:
        p.send_signal(signal.SIGTERM)  # as Ctrl-C (the launcher stops its nodes)
        try:
            p.wait(30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        token.undeclare()
        for sub in subs:
            sub.undeclare()
        z.close()
    span = {t: [b for tm, b in v if t0 <= tm <= t1] for t, v in got.items()}
    status = [M.decode("sim/status", b) for b in span["sim/status"]][1:-1]  # full windows

    def rate(topic):  # messages over the span of their own arrivals: the slope
        t = [tm for tm, _ in got[topic] if t0 <= tm <= t1]
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 2 else float("nan")

    return {
        "p99_ms": [s.jitter_p99_ms for s in status],
        "overruns": status[-1].overruns - status[0].overruns if status else 0,
        "command_hz": rate("guidance/command"),
        "footprint_hz": rate("guidance/footprint"),
    }


def profile_top(label: str, fn, n: int = 12) -> list[str]:
    """The top n functions by cumulative time of fn() (run 5 times), ours and numpy's:
    where a footprint or a cycle spends its time."""
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(5):
        fn()
    prof.disable()
    out = io.StringIO()
    st = pstats.Stats(prof, stream=out)
    st.sort_stats("cumulative").print_stats(n)
    lines = [ln for ln in out.getvalue().splitlines() if ln.strip()]
    head = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("ncalls"))
    return [f"profile, {label} (5 calls, by cumulative time):"] + [
        "  " + ln.replace(str(ROOT) + "/", "") for ln in lines[head:]
    ]


def nominal_loop(sc):
    """The nominal closed loop: its row, every cycle's (state, steering, warm start)."""
    cycles = []
    last = [None]

    def on_cycle(st, s):
        cycles.append((st, s, last[0]))
        if s.converged or s.reachable:
            last[0] = (s.alpha_deg, s.bank_deg)

    row = mc.fly(sc, None, MC_PERIOD_S, on_cycle=on_cycle)
    return row, cycles


def open_loop(sc, disp, trim):
    """Misses (m) of the dispersed worlds flown holding `trim` (α biased as in mc.fly)."""
    out = []
    for d in disp:
        sim = Simulation(mc.truth_scenario(sc, d))
        sim.reset(trim[0] + d.alpha_bias_deg, trim[1])
        while not sim.done:
            sim.tick()
        out.append(sim.summary()["miss_m"])
    return np.array(out)


def main() -> None:
    print(machine_line())
    t_all = time.perf_counter()
    sec = {k: [] for k in ("warm", "fp", "threads", "cycle", "mc", "rates")}
    notes: list[str] = []
    tables = []
    profiles: list[str] = []

    def add(section, *row):
        sec[section].append(Row(*row))

    for name in SCENARIOS:
        sc = load(name).with_rate(MC_RATE_HZ)
        short = name.split("-")[1] if name.startswith("etkin") else name.split("-")[-1]
        t0 = time.perf_counter()
        warm(sc)
        pred = Predictor(sc)
        footprint(pred)  # first call: the rest of the JIT
        if name == SCENARIOS[0]:
            add(
                "warm",
                "warm-up: numba cache load, first footprint",
                time.perf_counter() - t0,
                "s",
                "in no timing below",
            )

        # ---- the nominal closed loop: cycle times, the mid-flight state
        row, cycles = nominal_loop(sc)
        ms = np.array([s.compute_ms for _, s, _ in cycles[1:]])
        mid_st, mid_s, mid_warm = min(
            cycles, key=lambda c: abs(c[0].t_ns * 1e-9 - 0.5 * row["time_of_flight_s"])
        )
        t_mid = mid_st.t_ns * 1e-9
        dest = sc.destination

        # ---- 1. footprint from the start and from mid-flight
        for where, state, slew in (("start", None, False), (f"t={t_mid:.0f} s", mid_st, True)):
            p = Predictor(sc)
            best, fp, _ = best_of(lambda: published(p, state, dest), repeats=7, budget_s=3.0)
            st = initial_state(sc) if state is None else state
            trims = np.array(
                [(a, b) for a in fp.alphas_deg for b in fp.banks_deg] + [current_trim(st)]
            )
            t_raw, n = raw_kernel(p, st, trims, slew)
            t_pred, _, _ = best_of(lambda: p.predict(st, trims, slew=slew), repeats=7, budget_s=2.0)
            t_fp, t_kern = kernel_share(lambda: published(p, state, dest))
            t_all, r, _ = best_of(
                lambda: vehicle_footprint(p, state, destination=dest), repeats=5, budget_s=2.0
            )
            add(
                "fp",
                f"{short}: footprint from {where} ({len(trims) - 1}+1 trims, "
                f"{fp.trajectories} flown) over the raw batch of its {n} trims",
                best / t_raw,
                "x",
                f"{best * 1e3:.3g} ms; raw propagate_batch {t_raw * 1e3:.3g} ms; predict "
                f"{t_pred * 1e3:.3g} ms; its own kernel calls (grid + edge bisections) "
                f"{t_kern * 1e3:.3g} ms = {t_fp / t_kern:.3g}x",
                f"<= {FOOTPRINT_RATIO_TARGET:g}x",
                best / t_raw <= FOOTPRINT_RATIO_TARGET,
            )
            if short == "glider" and state is None:
                add(
                    "fp",
                    f"{short}: footprint from {where}, one thread",
                    best * 1e3,
                    "ms",
                    "",
                    f"< {GLIDER_FOOTPRINT_TARGET_MS:g} ms",
                    best * 1e3 < GLIDER_FOOTPRINT_TARGET_MS,
                )
            add(
                "fp",
                f"{short}: footprint from {where} with the recommendation that sets its "
                "'inside' (what the guidance node publishes)",
                t_all * 1e3,
                "ms",
                f"{r.footprint.trajectories} trajectories; the footprint alone {best * 1e3:.3g} ms",
            )
            notes.append(
                f"{short} footprint from {where}: {int(fp.grid.valid.sum())} of "
                f"{len(fp.grid)} grid trims valid, destination "
                f"{'inside' if fp.destination_inside else 'outside'}, "
                f"{fp.trajectories - n} edge bisections"
            )
            if best / t_raw > FOOTPRINT_RATIO_TARGET:
                # the footprint's time beyond the raw batch, by where it goes: the kernel
                # flying the edge bisections (the boundary's refinement), and the Python
                # around every batch and the outline (raster, contour, simplification)
                notes.append(
                    f"{short} footprint from {where}, why over {FOOTPRINT_RATIO_TARGET:g}x: "
                    f"the edge bisections' kernel time {(t_kern - t_raw) * 1e3:.3g} ms "
                    f"({(t_kern - t_raw) / t_raw:.2f}x the raw batch), the work around the "
                    f"kernel (rows, outline) {(t_fp - t_kern) * 1e3:.3g} ms "
                    f"({(t_fp - t_kern) / t_raw:.2f}x); the target leaves "
                    f"{(FOOTPRINT_RATIO_TARGET - 1) * t_raw * 1e3:.3g} ms for both"
                )

        p0 = Predictor(sc)
        best, fp, _ = best_of(lambda: published(p0, None, dest, refine=0), repeats=7, budget_s=2.0)
        add(
            "fp",
            f"{short}: footprint grid only, no edge refinement ({len(fp.grid)} trims)",
            best * 1e3,
            "ms",
            "the lower bound of the footprint's cost",
        )

        if name == SCENARIOS[0]:
            pf = Predictor(sc)
            profiles += profile_top(
                f"{short} footprint from the start", lambda: published(pf, None, dest)
            )
        else:
            pc = Predictor(sc)
            profiles += profile_top(
                f"{short} command cycle at t={t_mid:.0f} s",
                lambda: steer(pc, mid_st, dest, start=mid_warm),
            )

        # ---- 2a. every cycle of the nominal closed loop
        first = cycles[0][1]
        add(
            "cycle",
            f"{short}: command cycle p50, nominal closed loop ({len(ms)} cycles)",
            float(np.percentile(ms, 50)),
            "ms",
            f"first cycle (cold: footprint + {first.iterations} iterations) "
            f"{first.compute_ms:.3g} ms",
        )
        p95 = float(np.percentile(ms, 95))
        add(
            "cycle",
            f"{short}: command cycle p95, nominal closed loop",
            p95,
            "ms",
            f"max {ms.max():.3g} ms; {int(np.sum(ms >= CYCLE_TARGET_MS))} of {len(ms)} cycles "
            f">= {CYCLE_TARGET_MS:g} ms",
            f"< {CYCLE_TARGET_MS:g} ms",
            p95 < CYCLE_TARGET_MS,
        )
        add(
            "cycle",
            f"{short}: command cycle max, nominal closed loop",
            float(ms.max()),
            "ms",
            "",
            f"< {CYCLE_MAX_TARGET_MS:g} ms",
            float(ms.max()) < CYCLE_MAX_TARGET_MS,
        )

        # ---- 2b. one warm-started cycle at the mid-flight state, against the bare kernel
        p = Predictor(sc)
        best, s, _ = best_of(
            lambda: steer(p, mid_st, dest, start=mid_warm), repeats=7, budget_s=2.0
        )
        if s.mode == "alpha_bank":
            a, b = s.alpha_deg, s.bank_deg
            trims = [(a, b), (a + H_ALPHA_DEG, b), (a, b + H_BANK_DEG)]
            what = f"Newton batch of 3, {s.iterations} iterations"
        else:
            trims = (
                [(s.alpha_deg, 0.0)]
                + [(s.alpha_deg, m) for m in np.linspace(0.0, p.vehicle.bank_max_deg, 37)[1:]]
                + [(s.alpha_deg, -m) for m in np.linspace(0.0, p.vehicle.bank_max_deg, 37)[1:]]
            )
            what = f"bank scan of {len(trims)}, {s.iterations} regula falsi iterations"
        t_raw, n = raw_kernel(p, mid_st, trims, True)
        add(
            "cycle",
            f"{short}: command cycle at t={t_mid:.0f} s, warm start ({s.mode})",
            best * 1e3,
            "ms",
            f"raw propagate_batch ({what}) {t_raw * 1e3:.3g} ms = "
            f"{best / t_raw:.3g}x; {s.trajectories} trajectories",
            f"< {CYCLE_TARGET_MS:g} ms",
            best * 1e3 < CYCLE_TARGET_MS,
        )

        # ---- 3. Monte Carlo
        n_runs = MC_RUNS[name]
        disp = mc.draw(n_runs, MC_SEED)
        s0 = steer(Predictor(sc), None, dest)  # the trim recommended at the start
        ol = open_loop(sc, disp, (s0.alpha_deg, s0.bank_deg))
        for mode in MC_MODES:
            res = mc.run(sc, n_runs, MC_SEED, MC_PERIOD_S, mode=mode)
            sm = res["summary"]
            m = sm["miss_m"]
            tag = f"{short} {mode}"
            add(
                "mc",
                f"{tag}: Monte Carlo {n_runs} runs, miss p50",
                m["p50"],
                "m",
                f"nominal closed loop {row['miss_m']:.3g} m; open loop p50 "
                f"{np.percentile(ol, 50):.4g} m",
            )
            add(
                "mc",
                f"{tag}: Monte Carlo {n_runs} runs, miss p95",
                m["p95"],
                "m",
                f"open loop (trim held) p95 {np.percentile(ol, 95):.4g} m = "
                f"{np.percentile(ol, 95) / m['p95']:.3g}x",
                f"< {MISS_TARGET_M:g} m",
                m["p95"] < MISS_TARGET_M,
            )
            si = sm["inside"]
            if si["runs"]:
                add(
                    "mc",
                    f"{tag}: Monte Carlo, miss p95 of the {si['runs']} runs inside the "
                    f"true footprint",
                    si["miss_m"]["p95"],
                    "m",
                    f"max {si['miss_m']['max']:.4g} m; limits exceeded {si['limits_exceeded']}",
                    f"< {MISS_TARGET_M:g} m",
                    si["miss_m"]["p95"] < MISS_TARGET_M,
                )
            if mode == "predictor-corrector":
                cyc = np.array([r["timing"]["steer_ms_p95"] for r in res["runs"]])
                add(
                    "mc",
                    f"{tag}: command cycle p95 over the dispersed runs",
                    float(np.median(cyc)),
                    "ms",
                    f"median of the runs' p95; worst run's p95 {cyc.max():.3g} ms",
                    f"< {CYCLE_TARGET_MS:g} ms",
                    float(np.median(cyc)) < CYCLE_TARGET_MS,
                )
            add(
                "mc",
                f"{tag}: Monte Carlo {n_runs} runs, miss max",
                m["max"],
                "m",
                f"open loop max {ol.max():.4g} m; {sm['within_target']} of {n_runs} within "
                f"{MISS_TARGET_M / 1e3:g} km",
            )
            add(
                "mc",
                f"{tag}: Monte Carlo {n_runs} runs, peak load p50 / max",
                sm["peak_load_g"]["max"],
                "g",
                f"p50 {sm['peak_load_g']['p50']:.3g} g; limit "
                f"{res['load_limit_g']:g} g; nominal {row['peak_load_g']:.3g} g",
            )
            add(
                "mc",
                f"{tag}: Monte Carlo {n_runs} runs, runs over a limit",
                sm["limits_exceeded"],
                "runs",
                ", ".join(f"{k} {v}" for k, v in sm["limits"].items()) or "none",
                "0",
                sm["limits_exceeded"] == 0,
            )
            tables.append((name, res, ol))
            notes.append(
                f"{tag} Monte Carlo: {n_runs} runs (seed {MC_SEED}) in "
                f"{res['wall_s']:.1f} s, outcomes "
                + ", ".join(f"{k} {v}" for k, v in sm["outcomes"].items())
                + f"; {sum(r['guidance']['unconverged_cycles'] for r in res['runs'])} "
                f"unconverged cycles of "
                f"{sum(r['guidance']['cycles'] for r in res['runs'])}"
            )
            g = [r["guidance"] for r in res["runs"]]
            along = np.abs([x["last_along_track_m"] for x in g])
            cross = np.abs([x["last_cross_track_m"] for x in g])
            modes = sorted({x["steer_mode"] for x in g})
            notes.append(
                f"{tag} Monte Carlo, the last cycle's predicted miss: |along-track| p50 "
                f"{np.percentile(along, 50) / 1e3:.3g} km, max {along.max() / 1e3:.3g} km; "
                f"|cross-track| p50 {np.percentile(cross, 50) / 1e3:.3g} km, max "
                f"{cross.max() / 1e3:.3g} km; steering {', '.join(modes)}, "
                f"{sum(x['bank_reversals'] for x in g)} bank reversals in all"
            )
            if "bank_only" in modes:
                notes.append(
                    f"{tag}: bank_only matches the range with |σ|; the sign is "
                    f"reversed when the other sign's landing has come to within the "
                    f"deadband of the destination, or past it (steering._lateral); the "
                    f"residual above is mostly cross-track"
                )
    th = threads_rows(SCENARIOS)
    for name in SCENARIOS:
        short = name.split("-")[1] if name.startswith("etkin") else name.split("-")[-1]
        one, two = th[f"{name} 1"], th[f"{name} 2"]
        add(
            "threads",
            f"{short}: footprint from start, 2 numba threads (reentry footprint --threads 2)",
            two["best_s"] * 1e3,
            "ms",
            f"1 thread {one['best_s'] * 1e3:.3g} ms: {two['best_s'] / one['best_s']:.3g}x; "
            f"first call with 2 threads {two['first_s']:.3g} s",
        )
    for name in SCENARIOS:
        short = name.split("-")[1] if name.startswith("etkin") else name.split("-")[-1]
        before = None
        for label, c_hz, f_hz in RATES:
            r = rates_run(name, c_hz, f_hz)
            p99 = r["p99_ms"]
            med = float(np.median(p99)) if p99 else float("nan")
            after = before is not None
            add(
                "rates",
                f"{short}: sim 100 Hz jitter p99 (median of ~1 s windows), guidance {label}",
                med,
                "ms",
                (f"{med / before:.3g}x before; " if after else "")
                + f"worst window {max(p99):.3g} ms of {len(p99)}, {r['overruns']} overruns; "
                f"guidance kept {r['command_hz']:.3g} Hz command, {r['footprint_hz']:.3g} Hz "
                "footprint",
                f"< {CLOCK_P99_TARGET_MS:g} ms" if after else "",
                med < CLOCK_P99_TARGET_MS if after else None,
            )
            before = med
            if after:
                add(
                    "rates",
                    f"{short}: guidance rates kept in real time (footprint)",
                    r["footprint_hz"],
                    "Hz",
                    f"command {r['command_hz']:.3g} Hz (>= {c_hz:g})",
                    f">= {f_hz:g} Hz",
                    r["footprint_hz"] >= 0.95 * f_hz and r["command_hz"] >= 0.95 * c_hz,
                )
    rows = [r for part in sec.values() for r in part]
    notes.append(
        f"Monte Carlo dispersions: density factor 0.7-1.3 (unknown to guidance), entry "
        f"angle ±0.2°, α bias ±1° (unseen by guidance), wind 0-50 m/s from anywhere; "
        f"command every {MC_PERIOD_S:g} s of sim time, sim at {MC_RATE_HZ:g} Hz, one "
        f"worker; open loop: the start's recommended trim held in the same worlds"
    )
    notes.append(f"module wall time {time.perf_counter() - t_all:.1f} s")
    print_table(
        "guidance: footprint, command cycle, Monte Carlo (single core, best of repeats)",
        rows,
        notes,
    )
    print()
    print("\n".join(profiles))
    for name, res, ol in tables:
        print()
        print(f"Monte Carlo per run: {name}, {res['n_runs']} runs, seed {res['seed']}")
        print(
            "run  density  dfpa_deg  abias_deg  wind_mps  from_deg  outcome      miss_m   "
            "open_loop_m  peak_g  rho_est"
        )
        for r, o in zip(res["runs"], ol):
            d = r["dispersion"]
            print(
                f"{r['run']:3d}  {d['density_factor']:7.3f}  {d['fpa_delta_deg']:+8.3f}  "
                f"{d['alpha_bias_deg']:+9.3f}  {d['wind_mps']:8.1f}  {d['wind_from_deg']:8.0f}"
                f"  {r['outcome']:11s}  {r['miss_m']:7.0f}  {o:11.0f}  "
                f"{r['peak_load_g']:6.2f}  {r['guidance']['density_estimate']:7.3f}"
            )


if __name__ == "__main__":
    main()
