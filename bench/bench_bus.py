"""Bus benchmark: the zenoh closed loop, the sim clock and the recorder, in one run.

Every figure is read against a baseline measured in the same run (the machine
is shared and noisy: compare ratios between runs, not seconds). Real processes
everywhere a real run has them (`python -m simnode.sim`, `python -m
pilot_node.node`, `python -m flightlog.recorder`), on the peer
config of `contract.bus`, each node listening on its own loopback port and
connecting to the others (a full mesh, as `reentry run` wires it).

1. State -> control round trip through the real pilot process: the bench
   publishes real SimStates (states of etkin-glider-earth, ~600 B) on
   sim/state and waits for the pilot/control answering that step. Baseline:
   a bare ping-pong with a minimal echo subprocess (this module with --echo:
   same payloads, same config, same publisher options as the pilot's), in
   interleaved blocks so that both see the same machine. Target: pilot p50
   <= 1.5x the bare p50, p99 < 2 ms.
2. Tick jitter of simnode.sim.clock.TickClock at 50, 100, 1000 Hz (in this
   process, no session open): p50/p99/max lateness, drift = elapsed - k*period
   at the end; baseline: a relative `sleep(period)` loop at 100 Hz. Then the
   real sim node in realtime at 100 Hz (with a hold pilot) for ~5 s, from its
   sim/status messages (jitter over each ~1 s window, overruns).
3. Lockstep closed loop on etkin-glider-earth at 10 Hz (8341 steps): sim +
   pilot, and sim + pilot + recorder (MCAP to a temp dir), steps/s from the
   sim's --json status (sim time / real-time factor: the loop only, start-up
   excluded). Baselines: the same Simulation ticking in-process, without and
   with the per-step CPU work of both nodes (observe, encode, decode, gate).
   Target >= 2000 steps/s. If a configuration misses, the sim node is run once
   more under cProfile and the calls that dominate its loop are printed.
4. Recorder throughput: N sim/states published as fast as BLOCK allows to a
   recorder subprocess (the bench serves sim/scenario), time until the file is
   closed (its liveliness token goes); zero loss checked with
   flightlog.reader.read_mcap (count == N, steps in order).
   Baselines: the raw mcap Writer in-process on the same payloads (same chunk
   size and compression as the recorder), and the recorder's writer-thread
   work (Recorder._handle) in-process without zenoh.

All subprocesses are killed in the end, whatever happened.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid

import numpy as np
import zenoh

from bench.common import Row, machine_line, print_table
from contract import bus
from contract import messages as M

SCENARIO = "etkin-glider-earth"
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = sys.executable

RT_BLOCKS, RT_PER_BLOCK, RT_WARM = 4, 500, 100
RT_RATIO_TARGET, RT_P99_TARGET_MS = 1.5, 2.0
CLOCK_RUNS = ((50.0, 2.0), (100.0, 3.0), (1000.0, 2.0))  # (Hz, seconds)
CLOCK_P99_TARGET_MS = 1.0
DRIFT_TARGET_MS = 1.0
RT_SIM_S = 5.0
LOCKSTEP_RATE_HZ = 10.0
STEPS_TARGET = 2000.0
LOCKSTEP_REPEATS = 2
REC_N = 50_000
REC_TARGET = 2 * STEPS_TARGET  # state + control per lockstep step at the target rate
BLOCK = zenoh.CongestionControl.BLOCK


# ---------------------------------------------------------------------------------------
# processes
class Procs:
    """Subprocesses of the run, their stderr in files; kill_all() in a finally."""

    def __init__(self, tmp: str):
        self.tmp = tmp
        self.all: list[tuple[str, subprocess.Popen]] = []

    def spawn(self, name: str, args: list[str], stdout=None, cpus=None) -> subprocess.Popen:
        """`python ARGS`; cpus: pin it (and every thread it starts) to these cores."""
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        err = open(os.path.join(self.tmp, f"{name}.{len(self.all)}.err"), "w")
        out = stdout if stdout is not None else err
        pre = (lambda: os.sched_setaffinity(0, cpus)) if cpus else None
        p = subprocess.Popen(
            [PY, *args],
            cwd=REPO,
            env=env,
            stdout=out,
            stderr=err,
            stdin=subprocess.DEVNULL,
            preexec_fn=pre,
        )
        p._bench_err = err  # noqa: SLF001 - closed in stop()
        self.all.append((name, p))
        return p

    def stop(self, p: subprocess.Popen, grace_s: float = 3.0, sig=signal.SIGTERM) -> int:
        if p.poll() is None:
            try:
                p.send_signal(sig)
                p.wait(timeout=grace_s)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        p._bench_err.close()
        return p.returncode

    def finish(self, p: subprocess.Popen, wait_s: float) -> int:
        """Let it end by itself for wait_s, then stop it."""
        try:
            p.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            pass
        return self.stop(p)

    def stderr_of(self, p: subprocess.Popen, n: int = 1500) -> str:
        try:
            p._bench_err.flush()
            with open(p._bench_err.name) as f:
                return f.read()[-n:]
        except OSError:
            return ""

    def kill_all(self) -> None:
        for _, p in self.all:
            if p.poll() is None:
                p.kill()
        for _, p in self.all:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
            if not p._bench_err.closed:
                p._bench_err.close()


def net_args(eps: dict[str, str], role: str) -> list[str]:
    """--listen own --connect every other: the full mesh of reentry.launch."""
    out = ["--listen", eps[role]]
    for r, ep in eps.items():
        if r != role:
            out += ["--connect", ep]
    return out


def wait_token(z: zenoh.Session, key: str, proc: subprocess.Popen, timeout_s: float = 20.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"{key}: process exited early ({proc.returncode})")
        if any(r.ok is not None for r in z.liveliness().get(key, timeout=0.3)):
            return
        time.sleep(0.05)
    raise RuntimeError(f"no liveliness token {key} within {timeout_s} s")


def pct(a, q) -> float:
    return float(np.percentile(np.asarray(a), q))


# ---------------------------------------------------------------------------------------
# payloads: real states of the scenario
def real_states(n_pool: int = 400, rate_hz: float = 10.0) -> list[dict]:
    """observe() dicts of a real flight, about evenly spread over the entry."""
    from simnode.scenario import load
    from simnode.sim.simulation import Simulation

    sim = Simulation(load(SCENARIO).with_rate(rate_hz))
    out = []
    while not sim.done and len(out) < n_pool:
        for _ in range(20):
            if sim.done:
                break
            sim.tick()
        d = sim.observe()
        d.pop("t_s")
        out.append(d)
    return out


def state_payload(pool: list[dict], i: int, phase: str | None = None) -> bytes:
    d = dict(pool[i % len(pool)])
    d["step"] = i
    if phase is not None:
        d["phase"] = phase
    elif d["phase"] == "ended":
        d["phase"] = "entry"
    return M.encode(M.make(M.SimState, t_ns=i * 100_000_000, **d))


# ---------------------------------------------------------------------------------------
# 1. round trip
def _ping_block(pub, q: queue.SimpleQueue, payloads, match, timeout_s: float = 1.0):
    lat, lost = [], 0
    for i, p in payloads:
        t0 = time.perf_counter()
        pub.put(p)
        deadline = t0 + timeout_s
        while True:
            left = deadline - time.perf_counter()
            try:
                t, data = q.get(timeout=max(left, 0.0))
            except queue.Empty:
                lost += 1
                break
            if match(data, i, p):
                lat.append(t - t0)
                break
    return lat, lost


def _warm(pub, q, make_payload, match, counter, deadline_s: float = 15.0) -> None:
    """Ping until RT_WARM consecutive answers (subscriptions propagated, caches warm)."""
    ok = 0
    deadline = time.monotonic() + deadline_s
    while ok < RT_WARM:
        if time.monotonic() > deadline:
            raise RuntimeError(f"round trip warm-up: no steady answers within {deadline_s} s")
        i = next(counter)
        lat, lost = _ping_block(pub, q, [(i, make_payload(i))], match, timeout_s=0.2)
        ok = ok + 1 if lat else 0


def bench_round_trip(procs: Procs, pool, add, notes) -> dict:
    import itertools

    sid = f"bb{uuid.uuid4().hex[:8]}"
    eps = {r: bus.free_tcp_endpoint() for r in ("bench", "echo", "pilot")}
    echo = procs.spawn(
        "echo",
        [
            "-m",
            "bench.bench_bus",
            "--echo",
            "--session",
            sid,
            *net_args({"bench": eps["bench"], "echo": eps["echo"]}, "echo"),
        ],
    )
    pilot = procs.spawn(
        "pilot",
        [
            "-m",
            "pilot_node.node",
            "--pilot",
            "hold",
            "--session",
            sid,
            *net_args({"bench": eps["bench"], "pilot": eps["pilot"]}, "pilot"),
        ],
    )
    z = bus.open_session([eps["bench"]], [eps["echo"], eps["pilot"]])
    q_echo, q_pilot = queue.SimpleQueue(), queue.SimpleQueue()
    pc_dec = M._decoders["pilot/control"]  # noqa: SLF001 - the same decoder
    try:
        subs = [
            z.declare_subscriber(
                f"bench/{sid}/pong",
                lambda s: q_echo.put((time.perf_counter(), s.payload.to_bytes())),
            ),
            z.declare_subscriber(
                M.TOPICS["pilot/control"].key(sid),
                lambda s: q_pilot.put((time.perf_counter(), s.payload.to_bytes())),
            ),
        ]
        # the bench publishes exactly like the sim node does (BLOCK, not express)
        pub_ping = z.declare_publisher(f"bench/{sid}/ping", congestion_control=BLOCK)
        pub_state = z.declare_publisher(M.TOPICS["sim/state"].key(sid), congestion_control=BLOCK)
        wait_token(z, f"bench/{sid}/alive/echo", echo)
        wait_token(z, M.alive_key(sid, "pilot", "pilot-1"), pilot)

        def m_echo(data, i, p):
            return data == p

        def m_pilot(data, i, p):
            return pc_dec.decode(data).step == i

        counter = itertools.count()
        payload = lambda i: state_payload(pool, i)  # noqa: E731
        _warm(pub_ping, q_echo, payload, m_echo, counter)
        _warm(pub_state, q_pilot, payload, m_pilot, counter)
        res = {"bare": ([], 0), "pilot": ([], 0)}
        for b in range(RT_BLOCKS):
            order = ("bare", "pilot") if b % 2 == 0 else ("pilot", "bare")
            for kind in order:
                ps = [(i, payload(i)) for i in itertools.islice(counter, RT_PER_BLOCK)]
                pub, q, m = (
                    (pub_ping, q_echo, m_echo) if kind == "bare" else (pub_state, q_pilot, m_pilot)
                )
                lat, lost = _ping_block(pub, q, ps, m)
                res[kind] = (res[kind][0] + lat, res[kind][1] + lost)
        for s in subs:
            s.undeclare()
    finally:
        z.close()
        procs.stop(echo)
        procs.stop(pilot)
    size = len(state_payload(pool, 10**6))
    out = {}
    for kind in ("bare", "pilot"):
        lat, lost = res[kind]
        a = np.array(lat) * 1e3
        out[kind] = dict(p50=pct(a, 50), p99=pct(a, 99), max=float(a.max()), n=len(a), lost=lost)
    b, p = out["bare"], out["pilot"]
    r50, r99 = p["p50"] / b["p50"], p["p99"] / b["p99"]
    add(
        f"round trip bare echo ({size} B each way), p50",
        b["p50"],
        "ms",
        f"p99 {b['p99']:.3g} max {b['max']:.3g} ms; n {b['n']}, lost {b['lost']}",
    )
    add(
        "round trip state -> pilot process -> control, p50",
        p["p50"],
        "ms",
        f"{r50:.3g}x bare p50",
        f"<= {RT_RATIO_TARGET:g}x bare",
        r50 <= RT_RATIO_TARGET,
    )
    add(
        "round trip state -> pilot process -> control, p99",
        p["p99"],
        "ms",
        f"{r99:.3g}x bare p99 ({b['p99']:.3g} ms)",
        f"< {RT_P99_TARGET_MS:g} ms",
        p["p99"] < RT_P99_TARGET_MS,
    )
    add(
        "round trip state -> pilot process -> control, max",
        p["max"],
        "ms",
        f"bare max {b['max']:.3g} ms; n {p['n']}, lost {p['lost']}",
    )
    notes.append(
        f"round trip: {RT_BLOCKS} interleaved blocks of {RT_PER_BLOCK} back-to-back "
        f"pings per kind after {RT_WARM} warm-up ones; the reply is handed from "
        "zenoh's thread to the waiting main thread through a queue (as the sim node "
        "hands controls to its loop through a Condition); the pilot answers with a "
        f"{len(M.encode(M.make(M.PilotControl, pilot_id='pilot-1', seq=1, step=1)))} B "
        "PilotControl, the echo with the same 600 B back"
    )
    if b["lost"] or p["lost"]:
        notes.append(f"round trip: replies lost (1 s timeout): bare {b['lost']}, pilot {p['lost']}")
    return out


# ---------------------------------------------------------------------------------------
# 2. clock
def bench_clock(add, notes) -> dict:
    from simnode.sim.clock import TickClock

    out = {}
    for rate, dur in CLOCK_RUNS:
        n = int(rate * dur)
        c = TickClock(rate)
        late = np.empty(n)
        for i in range(n):
            late[i] = c.wait()
        elapsed = c.elapsed_s()
        drift_ms = (elapsed - c.k * c.period_s) * 1e3
        a = np.abs(late) * 1e3
        out[rate] = dict(
            p50=pct(a, 50),
            p99=pct(a, 99),
            max=float(a.max()),
            drift=drift_ms,
            overruns=c.overruns,
            n=n,
        )
    # baseline: relative sleeps at 100 Hz
    period, n = 0.01, 200
    t0 = time.perf_counter()
    for _ in range(n):
        time.sleep(period)
    rel_drift = (time.perf_counter() - t0 - n * period) * 1e3
    for rate, dur in CLOCK_RUNS:
        o = out[rate]
        tgt = rate == 100.0
        add(
            f"TickClock {rate:g} Hz lateness p99",
            o["p99"],
            "ms",
            f"p50 {o['p50']:.3g} ms, max {o['max']:.3g} ms, {o['overruns']} overruns "
            f"in {o['n']} ticks",
            f"p99 < {CLOCK_P99_TARGET_MS:g} ms" if tgt else "",
            (o["p99"] < CLOCK_P99_TARGET_MS) if tgt else None,
        )
    for rate, dur in CLOCK_RUNS:
        o = out[rate]
        add(
            f"TickClock {rate:g} Hz drift (elapsed - k*period, {dur:g} s)",
            o["drift"],
            "ms",
            f"relative sleep(period) 100 Hz, 2 s: {rel_drift:+.3g} ms" if rate == 100.0 else "",
            f"|drift| < {DRIFT_TARGET_MS:g} ms",
            abs(o["drift"]) < DRIFT_TARGET_MS,
        )
    out["rel_drift"] = rel_drift
    return out


def bench_realtime_node(procs: Procs, add, notes, clock_res) -> None:
    sid = f"bb{uuid.uuid4().hex[:8]}"
    eps = {r: bus.free_tcp_endpoint() for r in ("sim", "pilot", "bench")}
    sim = procs.spawn(
        "sim-rt",
        [
            "-m",
            "simnode.sim",
            SCENARIO,
            "--clock",
            "realtime",
            "--rate-hz",
            "100",
            "--session",
            sid,
            "--wait-for",
            "pilot",
            "--json",
            *net_args(eps, "sim"),
        ],
        stdout=subprocess.PIPE,
    )
    pilot = procs.spawn(
        "pilot-rt", ["-m", "pilot_node.node", "--session", sid, *net_args(eps, "pilot")]
    )
    z = bus.open_session([eps["bench"]], [eps["sim"], eps["pilot"]])
    statuses = []
    states = {"n": 0, "t0": None, "t1": None}
    first = threading.Event()

    def on_state(s):
        t = time.perf_counter()
        if states["t0"] is None:
            states["t0"] = t
            first.set()
        states["t1"] = t
        states["n"] += 1

    def on_status(s):
        try:
            statuses.append(M.decode("sim/status", s.payload.to_bytes()))
        except M.MessageError:
            pass

    summary = None
    try:
        subs = [
            z.declare_subscriber(M.TOPICS["sim/state"].key(sid), on_state),
            z.declare_subscriber(M.TOPICS["sim/status"].key(sid), on_status),
        ]
        if not first.wait(30):
            raise RuntimeError("realtime sim: no sim/state within 30 s:\n" + procs.stderr_of(sim))
        time.sleep(RT_SIM_S)
        sim.send_signal(signal.SIGTERM)
        try:
            out, _ = sim.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            sim.kill()
            out, _ = sim.communicate()
        for line in reversed((out or b"").decode(errors="replace").splitlines()):
            if line.startswith("{"):
                summary = json.loads(line)
                break
        time.sleep(0.1)
        for s in subs:
            s.undeclare()
    finally:
        z.close()
        procs.stop(sim)
        procs.stop(pilot)
    final = (summary or {}).get("status") or {}
    wins = [s for s in statuses if s.step > 0]
    if not wins:
        notes.append("realtime sim: no sim/status received")
        return
    full = wins[:-1] if len(wins) > 1 else wins  # the last one may be a short window
    p99s = [s.jitter_p99_ms for s in full]
    worst = max(p99s)
    overruns = final.get("overruns", wins[-1].overruns)
    dur = (states["t1"] - states["t0"]) if states["n"] > 1 else float("nan")
    rate = (states["n"] - 1) / dur if states["n"] > 1 else float("nan")
    tc = clock_res[100.0]
    add(
        "sim node realtime 100 Hz: jitter p99, worst ~1 s window",
        worst,
        "ms",
        f"median window {statistics.median(p99s):.3g} ms; TickClock alone {tc['p99']:.3g} ms "
        f"= {worst / tc['p99']:.3g}x",
        f"< {CLOCK_P99_TARGET_MS:g} ms",
        worst < CLOCK_P99_TARGET_MS,
    )
    add(
        "sim node realtime 100 Hz: jitter max (all windows)",
        max(s.jitter_max_ms for s in wins),
        "ms",
        f"TickClock alone {tc['max']:.3g} ms",
    )
    add(
        "sim node realtime 100 Hz: overruns (tick > 1 period late)",
        overruns,
        "",
        f"in {final.get('step', wins[-1].step)} ticks; real-time factor "
        f"{final.get('real_time_factor', wins[-1].real_time_factor):.4g}",
        "0",
        overruns == 0,
    )
    add(
        "sim node realtime 100 Hz: sim/state received at the bench",
        rate,
        "msg/s",
        f"{states['n']} states in {dur:.3g} s",
    )
    notes.append(
        f"realtime sim node: {len(full)} full status windows "
        f"(p99 per window: {', '.join(f'{x:.2f}' for x in p99s)} ms), with a hold "
        "pilot answering every state and the bench subscribed to sim/state and "
        "sim/status; the jitter and overrun targets are the TickClock ones carried over"
    )


# ---------------------------------------------------------------------------------------
# 3. lockstep closed loop
def in_process_baselines() -> dict:
    from simnode.scenario import load
    from simnode.sim.control import ControlGate
    from simnode.sim.simulation import Simulation

    sc = load(SCENARIO).with_rate(LOCKSTEP_RATE_HZ)
    Simulation(sc).tick()  # kernels loaded
    sim = Simulation(sc)
    t0 = time.perf_counter()
    while not sim.done:
        sim.tick()
    t_tick = time.perf_counter() - t0
    n = sim.tick_index
    # the same plus the CPU work of both nodes per step, without the bus
    v = sc.model.vehicle
    gate = ControlGate((v.alpha_min_deg, v.alpha_max_deg), v.bank_max_deg, "pilot-1")
    sim = Simulation(sc)
    seq = 0
    t0 = time.perf_counter()
    while True:
        d = sim.observe()  # sim: publish state k
        d.pop("t_s")
        payload = M.encode(M.make(M.SimState, t_ns=round(sim.t_s * 1e9), paused=False, **d))
        st = M.decode("sim/state", payload)  # pilot: decode, answer
        seq += 1
        ctl = M.encode(M.make(M.PilotControl, pilot_id="pilot-1", seq=seq, step=st.step))
        dec = gate.submit(ctl, sim.tick_index)  # sim: gate, apply, tick
        sim.command(dec.msg.alpha_deg, dec.msg.bank_deg, dec.msg.jettison)
        if sim.done:
            break
        sim.tick()
    t_work = time.perf_counter() - t0
    return dict(n=n, tick=n / t_tick, work=sim.tick_index / t_work, substeps=sc.substeps)


def run_lockstep(
    procs: Procs, tmp: str, recorder: bool, profile_to: str | None = None, pin: bool = False
) -> dict:
    """One lockstep flight of real processes; pin: the sim alone on cpu 0, the others on 1."""
    sid = f"bb{uuid.uuid4().hex[:8]}"
    roles = ["sim", "pilot"] + (["recorder"] if recorder else [])
    eps = {r: bus.free_tcp_endpoint() for r in roles}
    prof = ["-m", "cProfile", "-o", profile_to] if profile_to else []
    t0 = time.perf_counter()
    sim = procs.spawn(
        "sim-ls",
        [
            *prof,
            "-m",
            "simnode.sim",
            SCENARIO,
            "--clock",
            "lockstep",
            "--rate-hz",
            str(LOCKSTEP_RATE_HZ),
            "--session",
            sid,
            "--wait-for",
            ",".join(roles[1:]),
            "--json",
            *net_args(eps, "sim"),
        ],
        stdout=subprocess.PIPE,
        cpus={0} if pin else None,
    )
    mcap_path = os.path.join(tmp, f"lockstep-{sid}.mcap")
    rec = None
    if recorder:
        rec = procs.spawn(
            "rec-ls",
            [
                "-m",
                "flightlog.recorder",
                "--session",
                sid,
                "--mcap",
                mcap_path,
                "--id",
                "bench",
                *net_args(eps, "recorder"),
            ],
            cpus={1} if pin else None,
        )
    pilot = procs.spawn(
        "pilot-ls",
        ["-m", "pilot_node.node", "--session", sid, *net_args(eps, "pilot")],
        cpus={1} if pin else None,
    )
    try:
        try:
            out, _ = sim.communicate(timeout=90 if profile_to else 45)
        except subprocess.TimeoutExpired:
            sim.kill()
            out, _ = sim.communicate()
            raise RuntimeError("lockstep sim did not finish in time:\n" + procs.stderr_of(sim))
        t_exit = time.perf_counter() - t0
        summary = None
        for line in reversed((out or b"").decode(errors="replace").splitlines()):
            if line.startswith("{"):
                summary = json.loads(line)
                break
        if sim.returncode != 0 or summary is None or not summary.get("status"):
            raise RuntimeError(f"lockstep sim exited {sim.returncode}:\n" + procs.stderr_of(sim))
        rec_rc = procs.finish(rec, 15.0) if rec else None  # it stops after the entry
        t_all = time.perf_counter() - t0
    finally:
        procs.stop(sim)
        procs.stop(pilot)
        if rec is not None:
            procs.stop(rec)
    st = summary["status"]
    loop_s = st["t_ns"] * 1e-9 / st["real_time_factor"]
    res = dict(
        steps=st["step"],
        loop_s=loop_s,
        steps_s=st["step"] / loop_s,
        wall_exit=t_exit,
        wall_all=t_all,
        outcome=summary["outcome"],
        rejected=st["controls_rejected"],
    )
    if recorder:
        res["rec_rc"] = rec_rc
        from mcap.reader import make_reader

        with open(mcap_path, "rb") as f:
            s = make_reader(f).get_summary()
        counts = (
            {
                ch.topic: s.statistics.channel_message_counts.get(cid, 0)
                for cid, ch in s.channels.items()
            }
            if s
            else {}
        )
        res["mcap"] = counts
        os.remove(mcap_path)
    return res


def profile_summary(path: str, n_top: int = 9) -> list[str]:
    """The calls that dominate the sim node's main thread (cProfile, wall clock)."""
    import pstats

    ps = pstats.Stats(path)
    stats = ps.stats  # (file, line, name) -> (cc, nc, tt, ct, callers)
    total = ps.total_tt
    run_ct = next(
        (v[3] for k, v in stats.items() if k[2] == "run" and k[0].endswith("node.py")), total
    )

    def label(k):
        f, ln, name = k
        return name if f == "~" else f"{os.path.basename(f)}:{ln} {name}"

    top = sorted(stats.items(), key=lambda kv: kv[1][2], reverse=True)[:n_top]
    lines = [
        f"SimNode.run {run_ct:.2f} s under cProfile (main thread; zenoh callbacks run on "
        "zenoh's threads, not here); by own time:"
    ]
    for k, v in top:
        lines.append(f"  {v[2]:7.3f} s {100 * v[2] / run_ct:5.1f} %  {v[1]:7d} calls  {label(k)}")
    groups = {
        "waiting for the pilot's control (Condition.wait -> lock.acquire)": lambda k: (
            "'acquire'" in k[2] and "lock" in k[2]
        ),
        "physics (tick + compiled advance)": lambda k: (
            k[2] in ("tick", "advance") and k[0].endswith(("sim.py", "integrate.py"))
        ),
        "observe (incl. great_circle_m)": lambda k: k[2] in ("observe", "great_circle_m"),
        "zenoh put": lambda k: "'put'" in k[2],
        "message make/encode": lambda k: k[2] in ("make", "encode") or "ncode" in k[2],
    }
    agg = {g: sum(v[2] for k, v in stats.items() if f(k)) for g, f in groups.items()}
    lines.append(
        "  grouped own time: " + "; ".join(f"{g} {100 * t / run_ct:.0f} %" for g, t in agg.items())
    )
    return lines


class _PutTimer:
    """A publisher whose put() is timed."""

    def __init__(self, pub, acc: list):
        self._pub, self._acc = pub, acc

    def put(self, payload, **kw):
        t0 = time.perf_counter()
        self._pub.put(payload, **kw)
        self._acc.append(time.perf_counter() - t0)


def loop_breakdown(procs: Procs) -> dict:
    """The sim node's lockstep loop, phase by phase: a real SimNode in this process (its
    methods wrapped with timers, nothing else changed) against a real pilot process."""
    from contract.node import Node, NodeConfig
    from simnode.scenario import load
    from simnode.sim.node import SimNode

    sid = f"bb{uuid.uuid4().hex[:8]}"
    eps = {r: bus.free_tcp_endpoint() for r in ("sim", "pilot")}
    pilot = procs.spawn(
        "pilot-bd", ["-m", "pilot_node.node", "--session", sid, *net_args(eps, "pilot")]
    )
    T = {k: [] for k in ("publish", "observe", "put", "reply", "gate", "wake", "tick")}
    mark = {}
    bus_node = Node(
        NodeConfig(
            role="sim",
            node_id="bench",
            session=sid,
            listen=(eps["sim"],),
            connect=(eps["pilot"],),
            status=False,
            watch_sim=False,
            signals=False,
        )
    )
    try:
        bus_node.open()
        node = SimNode(
            bus_node,
            load(SCENARIO).with_rate(LOCKSTEP_RATE_HZ),
            "lockstep",
            authority="pilot-1",
            wait_for=["pilot"],
            log=lambda *a, **k: None,
        )
        pc = time.perf_counter

        def timed(fn, acc, after=None):
            def w(*a, **k):
                t0 = pc()
                r = fn(*a, **k)
                t1 = pc()
                acc.append(t1 - t0)
                if after:
                    mark[after] = t1
                return r

            return w

        node._pub["sim/state"] = _PutTimer(node._pub["sim/state"], T["put"])  # noqa: SLF001
        node.sim.observe = timed(node.sim.observe, T["observe"])
        node.sim.tick = timed(node.sim.tick, T["tick"])
        node._publish_state = timed(node._publish_state, T["publish"], after="put")
        on_control = node._on_control

        def control(sample):
            t0 = pc()
            if "put" in mark:
                T["reply"].append(t0 - mark["put"])
            on_control(sample)
            mark["cb"] = pc()
            T["gate"].append(mark["cb"] - t0)

        i = next(
            i
            for i, s in enumerate(node._subs)  # noqa: SLF001
            if str(getattr(s, "key_expr", "")).endswith("pilot/control")
        )
        node._subs[i].undeclare()  # noqa: SLF001
        node._subs[i] = node._z.declare_subscriber(  # noqa: SLF001
            M.TOPICS["pilot/control"].key(sid), control
        )
        apply = node._apply_control

        def apply_timed():
            if "cb" in mark:
                T["wake"].append(pc() - mark.pop("cb"))
            apply()

        node._apply_control = apply_timed
        rc = node.run()
        st = node.final_status
        if rc != 0:
            raise RuntimeError(f"in-process sim node exited {rc}")
    finally:
        bus_node.close()
        procs.stop(pilot)
    steps_s = st.step / (st.t_ns * 1e-9 / st.real_time_factor)
    out = {"steps_s": steps_s, "step_us": 1e6 / steps_s}
    for k, v in T.items():
        a = np.array(v) * 1e6
        out[k] = (float(a.mean()), pct(a, 50)) if len(a) else (float("nan"),) * 2
    return out


def bench_lockstep(procs: Procs, tmp: str, add, notes) -> dict:
    base = in_process_baselines()
    runs = {False: [], True: []}
    for _ in range(LOCKSTEP_REPEATS):  # alternated: both see the same machine
        for recorder in (False, True):
            runs[recorder].append(run_lockstep(procs, tmp, recorder=recorder))
    plain, withrec = (max(runs[r], key=lambda x: x["steps_s"]) for r in (False, True))
    every = {r: ", ".join(f"{x['steps_s']:.0f}" for x in runs[r]) for r in runs}
    add(
        f"in-process Simulation.tick, {base['n']} ticks x {base['substeps']} substeps (no bus)",
        base["tick"],
        "steps/s",
        "baseline",
    )
    add(
        "in-process tick + observe/encode/decode/gate of both nodes (no bus)",
        base["work"],
        "steps/s",
        f"{1e6 / base['work']:.0f} us/step",
    )
    for name, r, rec in (
        ("sim + pilot", plain, False),
        ("sim + pilot + recorder (MCAP)", withrec, True),
    ):
        add(
            f"lockstep {name}, {r['steps']} steps, best of {len(runs[rec])}",
            r["steps_s"],
            "steps/s",
            f"runs {every[rec]}; {r['steps_s'] / base['tick']:.3g}x tick-only, "
            f"{r['steps_s'] / base['work']:.3g}x no-bus work",
            f">= {STEPS_TARGET:g}",
            r["steps_s"] >= STEPS_TARGET,
        )
    bad = [
        (x.get("mcap", {}), x)
        for x in runs[True]
        if x.get("mcap", {}).get("sim/state") != x["steps"] + 1
        or x.get("mcap", {}).get("pilot/control") != x["steps"]
    ]
    c = withrec.get("mcap", {})
    add(
        "lockstep + recorder: MCAP has every state and control",
        len(runs[True]) - len(bad),
        f"of {len(runs[True])} runs",
        f"sim/state {c.get('sim/state')}, pilot/control {c.get('pilot/control')} "
        f"(expected {withrec['steps'] + 1}, {withrec['steps']}); recorder rc "
        + ", ".join(str(x["rec_rc"]) for x in runs[True]),
        "all",
        not bad,
    )
    for name, r in (("sim + pilot", plain), ("sim + pilot + recorder", withrec)):
        notes.append(
            f"lockstep {name}: {1e6 / r['steps_s']:.0f} us per step; loop "
            f"{r['loop_s']:.2f} s, spawn-to-sim-exit {r['wall_exit']:.1f} s, all nodes "
            f"gone {r['wall_all']:.1f} s; outcome {r['outcome']}, controls rejected "
            f"{r['rejected']}"
        )
    # diagnosis: the same with each node pinned to a core (no migration between the cores)
    ncpu = len(os.sched_getaffinity(0))
    if ncpu >= 2:
        pp = run_lockstep(procs, tmp, recorder=False, pin=True)
        pr = run_lockstep(procs, tmp, recorder=True, pin=True)
        add(
            "  diagnosis: lockstep sim + pilot, sim on cpu 0, pilot on cpu 1",
            pp["steps_s"],
            "steps/s",
            f"{pp['steps_s'] / plain['steps_s']:.3g}x unpinned",
        )
        add(
            "  diagnosis: lockstep + recorder, sim on cpu 0, pilot + recorder on cpu 1",
            pr["steps_s"],
            "steps/s",
            f"{pr['steps_s'] / withrec['steps_s']:.3g}x unpinned",
        )
    # diagnosis: where a step's time goes, phase by phase (real SimNode, in this process)
    bd = loop_breakdown(procs)
    ph = (
        ("publish_state", "publish"),
        ("  of which observe", "observe"),
        ("  of which zenoh put", "put"),
        ("pilot reply (put done -> control callback)", "reply"),
        ("control callback (gate, notify)", "gate"),
        ("wake-up of the loop", "wake"),
        ("tick (physics)", "tick"),
    )
    known = sum(bd[k][0] for k in ("publish", "reply", "gate", "wake", "tick"))
    notes.append(
        f"lockstep loop, phase by phase (a real SimNode in the bench process, its "
        f"methods wrapped with timers, real pilot process; {bd['steps_s']:.0f} steps/s "
        f"= {bd['step_us']:.0f} us/step), mean / p50 us: "
        + "; ".join(f"{n} {bd[k][0]:.0f} / {bd[k][1]:.0f}" for n, k in ph)
        + f"; rest of the loop {bd['step_us'] - known:.0f}"
    )
    notes.append(
        f"in-process (warm, no bus) the same work is {1e6 / base['tick']:.0f} us tick, "
        f"{1e6 / base['work']:.0f} us for tick + observe + encode/decode + gate of "
        "both nodes"
    )
    missed = [
        (n, r)
        for n, r in (("sim + pilot + recorder", withrec), ("sim + pilot", plain))
        if min(x["steps_s"] for x in runs["recorder" in n]) < STEPS_TARGET
    ]
    if missed or os.environ.get("BENCH_BUS_PROFILE"):
        name, _ = missed[0] if missed else ("sim + pilot", plain)
        prof = os.path.join(tmp, "sim-node.prof")
        r = run_lockstep(procs, tmp, recorder="recorder" in name, profile_to=prof)
        notes.append(
            f"cProfile of the sim node, lockstep {name} (re-run under cProfile: "
            f"{r['steps_s']:.0f} steps/s with the profiler's overhead):"
        )
        notes.extend(profile_summary(prof))
    return dict(base=base, plain=plain, withrec=withrec)


# ---------------------------------------------------------------------------------------
# 4. recorder throughput
def bench_recorder(procs: Procs, tmp: str, pool, add, notes) -> None:
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    from flightlog.reader import ReadReport, read_mcap
    from flightlog.recorder import McapLog, Recorder
    from simnode.scenario import load

    n = REC_N
    payloads = [state_payload(pool, i) for i in range(n - 1)] + [
        state_payload(pool, n - 1, phase="ended")
    ]
    nbytes = sum(map(len, payloads))
    epoch = time.time_ns()

    # baseline a: the raw mcap Writer, the recorder's chunking and compression
    path = os.path.join(tmp, "raw.mcap")
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        w.start(profile="", library="bench")
        sid_ = w.register_schema(
            name="SimState",
            encoding="jsonschema",
            data=json.dumps(M.schema_of("sim/state")).encode(),
        )
        cid = w.register_channel(topic="sim/state", message_encoding="json", schema_id=sid_)
        t0 = time.perf_counter()
        for i, p in enumerate(payloads):
            t = epoch + i * 100_000_000
            w.add_message(channel_id=cid, log_time=t, data=p, publish_time=t, sequence=i)
        w.finish()
        t_raw = time.perf_counter() - t0
    os.remove(path)
    # baseline b: the recorder's writer-thread work, in-process (no zenoh, no queue)
    sess = "bbinproc"
    key = M.TOPICS["sim/state"].key(sess)
    path = os.path.join(tmp, "inproc.mcap")
    r = Recorder(sess, path)
    r._log = McapLog(path, sess)  # noqa: SLF001 - what run() sets up
    r.epoch_ns, r.epoch_source = epoch, "bench"
    t0 = time.perf_counter()
    for p in payloads:
        r._handle(("s", key, p, time.time_ns()))  # noqa: SLF001
    r._finish()  # noqa: SLF001
    t_inproc = time.perf_counter() - t0
    os.remove(path)

    # the real recorder process
    sid = f"bb{uuid.uuid4().hex[:8]}"
    eps = {"bench": bus.free_tcp_endpoint(), "recorder": bus.free_tcp_endpoint()}
    path = os.path.join(tmp, "recorded.mcap")
    quiet_s = 0.05
    rec = procs.spawn(
        "rec-tp",
        [
            "-m",
            "flightlog.recorder",
            "--session",
            sid,
            "--mcap",
            path,
            "--id",
            "bench",
            "--quiet-s",
            str(quiet_s),
            *net_args(eps, "recorder"),
        ],
    )
    z = bus.open_session([eps["bench"]], [eps["recorder"]])
    gone = threading.Event()
    t_gone = [None]

    def on_rec_alive(s):
        if s.kind == zenoh.SampleKind.DELETE:
            t_gone[0] = time.perf_counter()
            gone.set()

    try:
        info = M.encode(load(SCENARIO).info(epoch))
        qbl = z.declare_queryable(
            M.TOPICS["sim/scenario"].key(sid), lambda q: q.reply(q.key_expr, info)
        )
        alive = z.liveliness().declare_subscriber(
            M.alive_key(sid, "recorder", "bench"), on_rec_alive
        )
        pub = z.declare_publisher(
            M.TOPICS["sim/state"].key(sid),
            congestion_control=BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
        )
        wait_token(z, M.alive_key(sid, "recorder", "bench"), rec)
        time.sleep(0.3)  # the recorder's scenario query answered, our link settled
        t0 = time.perf_counter()
        for p in payloads:
            pub.put(p)
        t_put = time.perf_counter() - t0
        if not gone.wait(60):
            raise RuntimeError(
                "recorder did not close its file within 60 s:\n" + procs.stderr_of(rec)
            )
        t_done = t_gone[0] - t0 - quiet_s
        rc = procs.finish(rec, 15.0)  # it exits by itself once the file is closed
        for o in (qbl, alive, pub):
            o.undeclare()
    finally:
        z.close()
        procs.stop(rec, grace_s=5.0)
    rep = ReadReport(path)
    steps = [msg.step for _, _, msg in read_mcap(path, "sim/state", report=rep, warn=False)]
    zero_loss = len(steps) == n and steps == list(range(n)) and rep.complete
    with open(path, "rb") as f:
        recv = [
            msg.publish_time
            for _, _, msg in make_reader(f).iter_messages(
                topics=["sim/state"], log_time_order=False
            )
        ]
    recv_span = (max(recv) - min(recv)) * 1e-9 if len(recv) > 1 else float("nan")
    size = os.path.getsize(path)
    os.remove(path)
    rate = n / t_done
    add(
        f"raw mcap Writer.add_message in-process ({n} x {nbytes / n:.0f} B, zstd 1 MB chunks)",
        n / t_raw,
        "msg/s",
        "baseline",
    )
    add(
        "recorder writer-thread work in-process (decode + McapLog + LocationFix)",
        n / t_inproc,
        "msg/s",
        f"{t_raw / t_inproc:.3g}x raw Writer",
    )
    add(
        f"recorder process via zenoh, BLOCK: {n} sim/state -> file closed",
        rate,
        "msg/s",
        f"{rate * t_raw / n:.3g}x raw Writer, {rate * t_inproc / n:.3g}x in-process recorder",
        f">= {REC_TARGET:g} (derived)",
        rate >= REC_TARGET,
    )
    add(
        "recorder process: sim/state in the MCAP (read_mcap)",
        len(steps),
        "msgs",
        f"published {n}; steps in order: {steps == list(range(n))}; complete: {rep.complete}",
        f"== {n} (zero loss)",
        zero_loss,
    )
    notes.append(
        f"recorder: the file was closed {(t_done - t_put) * 1e3:.0f} ms after the last "
        "put: "
        + (
            "it kept up with the publisher, so the end-to-end figure is the publisher's "
            "pace, a lower bound of the recorder's capacity (whose in-process writer "
            "work is the ceiling)"
            if t_done - t_put < 0.25 * t_put
            else "the recorder lagged behind the publisher: the figure is its capacity"
        )
    )
    notes.append(
        f"recorder: publish side {n / t_put:.0f} msg/s ({t_put:.2f} s for the puts, "
        f"{nbytes / t_put / 1e6:.1f} MB/s); receive span in the recorder "
        f"(MCAP publish_time) {recv_span:.2f} s = {n / recv_span:.0f} msg/s; file "
        f"closed {t_done:.2f} s after the first put (token gone - quiet_s "
        f"{quiet_s:g} s, includes the footer); MCAP {size / 1e6:.1f} MB; recorder "
        f"exit code {rc}"
    )
    notes.append(
        f"recorder target derived, not given: at {STEPS_TARGET:g} steps/s a lockstep "
        f"run sends a state and a control per step, {REC_TARGET:g} msg/s"
    )


# ---------------------------------------------------------------------------------------
def main() -> None:
    print(machine_line())
    print(f"eclipse-zenoh {_version('eclipse-zenoh')}, mcap {_version('mcap')}")
    sec = {k: [] for k in ("rt", "clock", "rtnode", "lockstep", "rec")}
    notes: list[str] = []

    def adder(section):
        return lambda *row: sec[section].append(Row(*row))

    t_start = time.perf_counter()
    timing = {}
    with tempfile.TemporaryDirectory(prefix="bench-bus-") as tmp:
        procs = Procs(tmp)
        try:
            pool = real_states()
            for name, fn in (
                ("round trip", lambda: bench_round_trip(procs, pool, adder("rt"), notes)),
                ("clock", lambda: timing.__setitem__("clock", bench_clock(adder("clock"), notes))),
                (
                    "realtime node",
                    lambda: bench_realtime_node(procs, adder("rtnode"), notes, timing["clock"]),
                ),
                ("lockstep", lambda: bench_lockstep(procs, tmp, adder("lockstep"), notes)),
                ("recorder", lambda: bench_recorder(procs, tmp, pool, adder("rec"), notes)),
            ):
                t0 = time.perf_counter()
                try:
                    fn()
                except Exception as e:  # noqa: BLE001 - report, go on
                    import traceback

                    traceback.print_exc()
                    notes.append(f"{name}: FAILED: {type(e).__name__}: {str(e)[:600]}")
                    if name == "clock":
                        timing["clock"] = {100.0: dict(p99=float("nan"), max=float("nan"))}
                timing[name + " s"] = time.perf_counter() - t0
        finally:
            procs.kill_all()
    notes.append(
        "section times: "
        + ", ".join(f"{k[:-2]} {v:.1f} s" for k, v in timing.items() if k.endswith(" s"))
        + f"; total {time.perf_counter() - t_start:.1f} s"
    )
    rows = [r for part in sec.values() for r in part]
    print_table("bus: zenoh closed loop, clock, recorder (same-run baselines)", rows, notes)


def _version(dist: str) -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "?"


# ---------------------------------------------------------------------------------------
# the echo peer of the bare baseline: `python -m bench.bench_bus --echo ...`
def echo_main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.bench_bus --echo")
    ap.add_argument("--echo", action="store_true")
    ap.add_argument("--max-s", type=float, default=120.0, help="exit after this long anyway")
    bus.add_bus_args(ap)
    a = ap.parse_args(argv)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    z = bus.open_session(a.listen, a.connect)
    try:
        # the pilot's publisher options
        pub = z.declare_publisher(f"bench/{a.session}/pong", congestion_control=BLOCK, express=True)
        sub = z.declare_subscriber(
            f"bench/{a.session}/ping", lambda s: pub.put(s.payload.to_bytes())
        )
        token = z.liveliness().declare_token(f"bench/{a.session}/alive/echo")
        stop.wait(a.max_s)
        token.undeclare()
        sub.undeclare()
    finally:
        z.close()
    return 0


if __name__ == "__main__":
    if "--echo" in sys.argv[1:]:
        sys.exit(echo_main())
    main()
