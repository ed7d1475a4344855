"""`reentry soak`: a long real-time session, measured.

The sim at 100 Hz in real time, the recorder, the guidance node and the
autopilot, as processes on the loopback mesh of `reentry run`, for a set wall
time (`make soak`: 30 min of the deorbit glider, which flies 32 min; CI: 60 s
of the lecture's glider, guidance computing from the first second). Then the
sim is stopped (sim/command stop) and the flight log is checked.

What it measures and judges:
- memory: each node's resident set size every few seconds; growth from the
  end of the warm-up (a fifth of the run, at least 10 s: imports, compiled
  kernels and zenoh buffers have settled) to the end, < 10 % per node;
- overruns: the sim counts every tick that woke more than a period late
  (sim/status `overruns`), and measures each wake-up's lateness on its own
  (`jitter_max_ms` per status interval): in the log, every interval with a
  wake-up over a period late has counted an overrun, and no other has. The
  arrival lateness at the recorder is reported too (it adds the transport's
  and the recorder's own scheduling, so it informs, it does not judge);
- nothing missing from the MCAP: every step from 0 to the last, each once; as
  many pilot/control as the sim received (accepted + refused); sim/status
  about once a second.
The report is one JSON object (and `--png`: memory over time per node).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid

from contract import messages as M
from contract.node import Node, NodeConfig
from flightlog.reader import ReadReport, read_mcap
from reentry.launch import Mesh, cpu_plan, last_json_line, node_command, spawn, stop
from simnode.scenario import ScenarioError, load

MEMORY_GROWTH_MAX = 0.10
LATE_SLACK_S = 0.050


def rss_bytes(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _check_log(path: str, rate_hz: float, sim_status: dict) -> dict:
    """What the MCAP holds against what the sim says it did."""
    rep = ReadReport(path)
    steps, late, n_ctl, status_t = [], 0, 0, []
    prev_overruns, uncounted = None, 0
    period_ns = 1e9 / rate_hz
    first = None
    for topic, log_time, pub, msg in read_mcap(
        path,
        ["sim/state", "pilot/control", "sim/status"],
        report=rep,
        order="file",
        publish_time=True,
    ):
        if topic == "sim/state":
            steps.append(msg.step)
            if first is None:
                first = (msg.step, pub)
            # lateness of the arrival against the real-time schedule of the first state
            deadline = first[1] + (msg.step - first[0]) * period_ns
            if pub - deadline > period_ns + LATE_SLACK_S * 1e9:
                late += 1
        elif topic == "pilot/control":
            n_ctl += 1
        elif topic == "sim/status":
            status_t.append(msg.t_ns * 1e-9)
            # a status interval whose worst wake-up was over a period late must have
            # counted an overrun, and one that counted an overrun must have such a wake-up
            late_tick = msg.jitter_max_ms > 1e3 / rate_hz
            counted = prev_overruns is not None and msg.overruns > prev_overruns
            if prev_overruns is not None and late_tick != counted:
                uncounted += 1
            prev_overruns = msg.overruns
    missing = sorted(set(range(steps[0], steps[-1] + 1)) - set(steps)) if steps else []
    dups = len(steps) - len(set(steps))
    received = sim_status["controls_accepted"] + sim_status["controls_rejected"]
    gaps = [b - a for a, b in zip(status_t, status_t[1:])]
    return {
        "complete": rep.complete,
        "states": len(steps),
        "first_step": steps[0] if steps else None,
        "last_step": steps[-1] if steps else None,
        "steps_missing": len(missing),
        "steps_duplicated": dups,
        "controls_logged": n_ctl,
        "controls_the_sim_received": received,
        "status_messages": len(status_t),
        "status_gap_max_s": max(gaps) if gaps else None,
        "status_intervals_inconsistent": uncounted,
        # receiver-side: states that reached the recorder over a period + 50 ms after
        # their real-time deadline (the sim's lateness plus the transport's plus the
        # recorder's own scheduling: information, not a judgement)
        "states_late_in_log": late,
    }


def soak(
    scenario: str,
    seconds: float,
    rate_hz: float,
    out_dir: str,
    png: str | None = None,
    guidance_mode: str = "wingrove",
    progress=print,
) -> dict:
    os.makedirs(out_dir, exist_ok=True)
    session = f"soak-{uuid.uuid4().hex[:6]}"
    mcap = os.path.join(out_dir, f"{session}.mcap")
    roles = ["sim", "recorder", "guidance", "pilot", "soak"]
    mesh = Mesh(roles)
    sim_cpus, other_cpus = cpu_plan(True)
    log = open(os.path.join(out_dir, f"{session}.log"), "ab")
    sim_cmd = node_command(
        "sim",
        session,
        mesh.net("sim"),
        scenario,
        clock="realtime",
        rate_hz=rate_hz,
        authority="pilot-1",
        wait_for="recorder,guidance,pilot,soak",
        json=True,
    )
    procs = {"sim": spawn(sim_cmd, subprocess.PIPE, sim_cpus, stderr=log)}
    procs["recorder"] = spawn(
        node_command("recorder", session, mesh.net("recorder"), mcap=mcap),
        log,
        other_cpus,
        stderr=log,
    )
    procs["guidance"] = spawn(
        node_command("guidance", session, mesh.net("guidance"), mode=guidance_mode),
        log,
        other_cpus,
        stderr=log,
    )
    procs["pilot"] = spawn(
        node_command("pilot", session, mesh.net("pilot"), pilot="autopilot", pilot_id="pilot-1"),
        log,
        other_cpus,
        stderr=log,
    )
    node = Node(
        NodeConfig(
            role="soak",
            node_id="soak",
            session=session,
            listen=tuple(mesh.endpoints["soak"]),
            connect=tuple(mesh.peers("soak")),
            status=False,
            watch_sim=False,
            signals=False,
        )
    ).open()
    states = [0]
    node.subscribe("sim/state", lambda s: states.__setitem__(0, states[0] + 1), decode=False)
    node.announce()
    memory: dict[str, list[tuple[float, int]]] = {n: [] for n in procs}
    try:
        deadline = time.monotonic() + 90
        while states[0] == 0 and time.monotonic() < deadline:
            if procs["sim"].poll() is not None:
                raise RuntimeError(
                    f"the sim ended before the soak began "
                    f"(exit {procs['sim'].returncode}); see {log.name}"
                )
            time.sleep(0.05)
        t0 = time.monotonic()
        next_progress = t0 + max(10.0, seconds / 20)
        while (now := time.monotonic()) - t0 < seconds:
            for n, p in procs.items():
                r = rss_bytes(p.pid)
                if r is not None:
                    memory[n].append((now - t0, r))
            dead = [n for n, p in procs.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(
                    f"node {dead[0]} ended mid-soak (exit "
                    f"{procs[dead[0]].returncode}); see {log.name}"
                )
            if now >= next_progress:
                progress(
                    f"soak {now - t0:5.0f}/{seconds:.0f} s: {states[0]} states, "
                    + ", ".join(
                        f"{n} {memory[n][-1][1] / 2**20:.0f} MiB" for n in procs if memory[n]
                    )
                )
                next_progress = now + max(10.0, seconds / 20)
            time.sleep(min(2.0, max(0.5, seconds / 300)))
        node.z.put(
            node.key("sim/command"),
            M.encode(M.make(M.SimCommand, action="stop", pilot_id="operator")),
        )
        out, _ = procs["sim"].communicate(timeout=30)
        stop(procs, (("recorder", 20.0), ("guidance", 10.0), ("pilot", 10.0)))
    finally:
        node.close()
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        stop(procs, tuple((n, 5.0) for n in procs))
        log.close()
    summary = last_json_line(out)
    status = summary["status"]
    warm = max(10.0, seconds / 5)
    growth = {}
    for n, series in memory.items():
        ref = [r for t, r in series if t >= warm]
        if len(ref) >= 2:
            growth[n] = {
                "rss_at_warm_mib": ref[0] / 2**20,
                "rss_end_mib": ref[-1] / 2**20,
                "growth": ref[-1] / ref[0] - 1.0,
            }
    logcheck = _check_log(mcap, rate_hz, status)
    report = {
        "scenario": scenario,
        "seconds": seconds,
        "rate_hz": rate_hz,
        "session": session,
        "mcap": mcap,
        "outcome": summary["outcome"],
        "sim": {
            k: status[k]
            for k in (
                "step",
                "overruns",
                "jitter_p99_ms",
                "jitter_max_ms",
                "real_time_factor",
                "controls_accepted",
                "controls_rejected",
            )
        },
        "memory": growth,
        "log": logcheck,
    }
    failures = []
    for n, g in growth.items():
        if g["growth"] >= MEMORY_GROWTH_MAX:
            failures.append(f"{n} memory grew {100 * g['growth']:.1f} % (limit 10 %)")
    if logcheck["steps_missing"] or logcheck["steps_duplicated"]:
        failures.append(
            f"{logcheck['steps_missing']} steps missing, "
            f"{logcheck['steps_duplicated']} duplicated in the MCAP"
        )
    if logcheck["last_step"] != status["step"]:
        failures.append(
            f"the MCAP ends at step {logcheck['last_step']}, the sim at {status['step']}"
        )
    # the answer to the last state is in flight when the sim stops: the log may hold one more
    if not 0 <= logcheck["controls_logged"] - logcheck["controls_the_sim_received"] <= 1:
        failures.append(
            f"{logcheck['controls_logged']} pilot/control in the MCAP, the sim "
            f"received {logcheck['controls_the_sim_received']}"
        )
    if logcheck["status_intervals_inconsistent"]:
        failures.append(
            f"{logcheck['status_intervals_inconsistent']} sim/status intervals "
            "whose late wake-ups and counted overruns disagree"
        )
    report["failures"] = failures
    report["pass"] = not failures
    if png:
        _plot(memory, warm, png, report)
    return report


def _plot(memory, warm, png, report) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for n, series in memory.items():
        if series:
            ax.plot([t for t, _ in series], [r / 2**20 for _, r in series], label=n)
    ax.axvline(warm, color="grey", ls="--", lw=0.8, label="end of warm-up")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("resident set (MiB)")
    ax.set_title(
        f"soak: {report['scenario']} {report['rate_hz']:g} Hz, "
        f"{report['sim']['overruns']} overruns, " + ("PASS" if report["pass"] else "FAIL")
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def add_args(ap) -> None:
    ap.add_argument("--scenario", default="earth-deorbit-glider")
    ap.add_argument("--seconds", type=float, default=1800.0, help="wall time of the soak")
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--out", default="out/soak", help="directory of the MCAP, log and report")
    ap.add_argument("--png", help="memory over time, per node")
    ap.add_argument(
        "--guidance-mode", default="wingrove", choices=("wingrove", "predictor-corrector")
    )


def main(args) -> int:
    try:
        load(args.scenario)
    except ScenarioError as e:
        print(f"reentry soak: {e}", file=sys.stderr)
        return 2
    if not args.seconds > 0:
        print("reentry soak: --seconds must be > 0", file=sys.stderr)
        return 2
    try:
        report = soak(
            args.scenario,
            args.seconds,
            args.rate_hz,
            args.out,
            args.png,
            args.guidance_mode,
            progress=lambda s: print(s, file=sys.stderr, flush=True),
        )
    except RuntimeError as e:
        print(f"reentry soak: {e}", file=sys.stderr)
        return 1
    path = os.path.join(args.out, f"{report['session']}.json")
    with open(path, "w") as f:
        json.dump(report, f, indent=1)
    print(json.dumps(report))
    for msg in report["failures"]:
        print(f"reentry soak: FAIL: {msg}", file=sys.stderr)
    return 0 if report["pass"] else 1
