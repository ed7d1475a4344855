"""Replay benchmark: messages per second from a flight log to Rerun and to the bus.

The log: a whole lockstep-like flight of etkin-glider-earth at 10 Hz written
in-process with the recorder's writer (McapLog): every state, a control
answering each, the events, ~1 Hz status (~17k messages).

Baselines, same run, same file:
- raw mcap: `mcap.reader.make_reader(f).iter_messages()` without decoding —
  what reading costs at all;
- read_mcap: our reader, decoded into the msgspec Structs.

file → Rerun: `logtool.load` + `replay.to_rerun` to an .rrd in a temp dir
(what `reentry replay FILE --rrd OUT` does), messages per second.

file → bus: `replay.BusReplay` at `--speed max` to a subscriber in another
process (this module with --count) that counts until every message is in;
messages per second from the first put to the last receipt, zero loss and
order checked. Baseline: a bare loop of `put` of the same payloads on the same
publishers to the same subscriber — the bus's own ceiling here.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import uuid

from bench.common import Row, best_of, machine_line, print_table
from contract import bus
from contract import messages as M


def write_log(path: str, rate_hz: float = 10.0) -> int:
    """A whole flight to `path`, as the recorder writes it; returns the message count."""
    from flightlog.recorder import McapLog
    from simnode.scenario import load
    from simnode.sim.simulation import Simulation

    sc = load("etkin-glider-earth").with_rate(rate_hz)
    sim = Simulation(sc)
    log = McapLog(path, "bench")
    epoch = time.time_ns()
    log.add("sim/scenario", epoch, epoch, M.encode(sc.info(epoch)))
    log.metadata("scenario", {"name": sc.name, "toml": sc.toml_text, "session": "bench"})
    st = sim.state_message()
    log.add("sim/state", epoch + st.t_ns, epoch, M.encode(st))
    n = 2  # the scenario and the first state
    while not sim.done:
        k = sim.tick_index
        ctl = M.make(M.PilotControl, pilot_id="pilot-1", seq=k + 1, step=k, bank_deg=float(k % 40))
        log.add("pilot/control", epoch + st.t_ns, epoch, M.encode(ctl))
        sim.command(None, ctl.bank_deg)
        for e in sim.tick():
            log.add(
                "sim/event",
                epoch + round(e["t_s"] * 1e9),
                epoch,
                M.encode(
                    M.make(
                        M.SimEvent,
                        step=sim.tick_index,
                        t_ns=round(e["t_s"] * 1e9),
                        event=e["event"],
                        value=e["value"],
                    )
                ),
            )
            n += 1
        st = sim.state_message(False, k + 1, "pilot-1")
        log.add("sim/state", epoch + st.t_ns, epoch, M.encode(st))
        n += 2
        if sim.tick_index % round(rate_hz) == 0:
            status = M.make(
                M.SimStatus,
                step=st.step,
                t_ns=st.t_ns,
                clock="lockstep",
                rate_hz=rate_hz,
                paused=False,
                overruns=0,
                jitter_p50_ms=0.0,
                jitter_p99_ms=0.0,
                jitter_max_ms=0.0,
                real_time_factor=100.0,
                controls_accepted=k,
                controls_rejected=0,
                controls_clamped=0,
                rejected_by_reason={},
                pilot_id="pilot-1",
                pilots=["pilot-1"],
                pilot_silent=False,
            )
            log.add("sim/status", epoch + st.t_ns, epoch, M.encode(status))
            n += 1
    log.close()
    return n


def raw_iterate(path: str) -> int:
    from mcap.reader import make_reader

    n = 0
    with open(path, "rb") as f:
        for _ in make_reader(f).iter_messages(log_time_order=False):
            n += 1
    return n


def decoded(path: str) -> int:
    from flightlog.reader import read_mcap

    return sum(1 for _ in read_mcap(path, order="file"))


def to_rrd(path: str, rrd: str) -> int:
    from flightlog.logtool import load
    from flightlog.replay import to_rerun

    return to_rerun(load(path), rrd=rrd, say=lambda *a, **k: None)["messages"]


class Counter:
    """The subscriber process (this module with --count)."""

    def __init__(self, session: str, ep: str, n: int):
        self.p = subprocess.Popen(
            [sys.executable, "-m", "bench.bench_replay", "--count", session, ep, str(n)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def result(self, timeout_s: float = 90.0) -> dict:
        out, err = self.p.communicate(timeout=timeout_s)
        if self.p.returncode != 0:
            raise RuntimeError(f"counter exited {self.p.returncode}: {err[-800:]}")
        return json.loads(out.strip().splitlines()[-1])

    def kill(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()


def _wait_observer(z, session: str, timeout_s: float = 20.0) -> None:
    key = f"{M.PREFIX}/{session}/alive/observer/*"
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(r.ok is not None for r in z.liveliness().get(key, timeout=0.5)):
            time.sleep(0.1)
            return
    raise RuntimeError("the counting subscriber did not come up")


def bus_raw(items, n_expected: int) -> tuple[float, dict]:
    """Bare puts of the same payloads: (msg/s, counter result)."""
    import zenoh

    session, ep = f"bench-raw-{uuid.uuid4().hex[:6]}", bus.free_tcp_endpoint()
    z = bus.open_session([ep])
    c = Counter(session, ep, n_expected)
    try:
        pubs = {
            name: z.declare_publisher(
                t.key(session),
                congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE,
            )
            for name, t in M.TOPICS.items()
        }
        _wait_observer(z, session)
        t0 = time.time()
        for topic, _, payload in items:
            pubs[topic].put(payload)
        r = c.result()
        time.sleep(0.1)
    finally:
        c.kill()
        z.close()
    return r["n"] / (r["t_last"] - t0), r


def bus_replay(fl, n_expected: int) -> tuple[float, dict]:
    from flightlog.replay import BusReplay

    session, ep = f"bench-rp-{uuid.uuid4().hex[:6]}", bus.free_tcp_endpoint()
    rp = BusReplay(
        fl,
        session,
        speed=float("inf"),
        listen=[ep],
        wait_for=["observer"],
        say=lambda *a, **k: None,
    )
    c = Counter(session, ep, n_expected)
    try:
        rp.open()
        t_holder = {}
        orig = rp._play_once

        def timed():
            t_holder["t0"] = time.time()
            return orig()

        rp._play_once = timed
        rp.run()
        r = c.result()
    finally:
        c.kill()
        rp.close()
    return r["n"] / (r["t_last"] - t_holder["t0"]), r


def main() -> None:
    from flightlog.logtool import load
    from flightlog.replay import schedule

    print(machine_line())
    rows: list[Row] = []
    notes: list[str] = []
    with tempfile.TemporaryDirectory(prefix="bench-replay-") as tmp:
        path = os.path.join(tmp, "flight.mcap")
        n = write_log(path)
        size_mb = os.path.getsize(path) / 1e6
        notes.append(
            f"log: {n} messages, {size_mb:.1f} MB (zstd chunks), etkin-glider-earth at "
            "10 Hz, state + control every step"
        )
        t_raw, got, _ = best_of(lambda: raw_iterate(path), repeats=3)
        assert got == n, (got, n)
        raw = n / t_raw
        rows.append(Row("raw mcap iteration (baseline)", raw, "msg/s", "baseline"))
        t_dec, got, _ = best_of(lambda: decoded(path), repeats=3)
        rows.append(Row("read_mcap decoded", n / t_dec, "msg/s", f"{n / t_dec / raw:.2f}x raw"))
        t_rr, got, _ = best_of(lambda: to_rrd(path, os.path.join(tmp, "r.rrd")), repeats=2)
        assert got == n, (got, n)
        rows.append(
            Row("file → Rerun .rrd (load + views)", n / t_rr, "msg/s", f"{n / t_rr / raw:.2f}x raw")
        )
        fl = load(path)
        items = schedule(fl)
        n_bus = len(items)  # sim/scenario is a queryable, not a put
        raw_bus, r_raw = bus_raw(items, n_bus)
        rows.append(Row("bus: bare put of the payloads (baseline)", raw_bus, "msg/s", "baseline"))
        rp_bus, r_rp = bus_replay(fl, n_bus)
        rows.append(
            Row(
                "file → bus (BusReplay --speed max)",
                rp_bus,
                "msg/s",
                f"{rp_bus / raw_bus:.2f}x bare put",
                "≥ 0.5x bare put",
                rp_bus >= 0.5 * raw_bus,
            )
        )
        for name, r in (("bare put", r_raw), ("replay", r_rp)):
            ok = r["n"] == n_bus and r["in_order"]
            notes.append(
                f"{name}: {r['n']} of {n_bus} received, "
                f"{'in order' if r['in_order'] else 'OUT OF ORDER'}"
                + ("" if ok else "  *** LOSS ***")
            )
        notes.append(f"file → bus excludes loading the file ({n / t_dec:.0f} msg/s decoded, above)")
    print_table("replay: file → Rerun, file → bus (same-run baselines)", rows, notes)


def count_main(session: str, ep: str, n: int, timeout_s: float = 60.0) -> int:
    z = bus.open_session(connect=[ep])
    lock = threading.Lock()
    done = threading.Event()
    st = {"n": 0, "t_first": None, "t_last": None, "last_step": -1, "in_order": True}

    def on(sample):
        now = time.time()
        with lock:
            st["n"] += 1
            st["t_first"] = st["t_first"] or now
            st["t_last"] = now
            if str(sample.key_expr).endswith("sim/state"):
                step = json.loads(sample.payload.to_bytes())["step"]
                if step <= st["last_step"]:
                    st["in_order"] = False
                st["last_step"] = step
            if st["n"] >= n:
                done.set()

    sub = z.declare_subscriber(f"{M.PREFIX}/{session}/**", on)
    token = z.liveliness().declare_token(M.alive_key(session, "observer", "bench"))
    done.wait(timeout_s)
    with lock:
        print(json.dumps({k: st[k] for k in ("n", "t_first", "t_last", "in_order")}))
    token.undeclare()
    sub.undeclare()
    z.close()
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", nargs=3, metavar=("SESSION", "EP", "N"))
    a = ap.parse_args()
    if a.count:
        sys.exit(count_main(a.count[0], a.count[1], int(a.count[2])))
    main()
