"""Monte Carlo campaigns on Dask: how they scale, what Dask costs, the open-loop rate.

Everything in one run, on this machine, each rate against a baseline timed in the
same run:

1. Closed loop (`reentry.montecarlo.fly`, lunar-return-capsule, the sim at 10 Hz, a
   command every 2 s: the README table's settings), runs/s of
   a. the in-process serial loop (`montecarlo.run`'s), the baseline;
   b. a LocalCluster of 1 and of 2 single-threaded workers (`reentry.campaign`);
   c. a separate `dask scheduler` with 2 `dask worker` processes on loopback, the
      multi-host set-up on one machine.
   Each Dask rate is timed from the submission of the first chunk to the last row
   back; the cluster's start and every worker's first chunk (one run: the plugin's
   kernel load and the first run's own start-up) are one-offs, timed apart. Targets: 2 workers >= 1.7x
   one on these 2-core machines; Dask's overhead per task < 5 % of its run time: on
   1 worker, the wall time not spent in the runs themselves (their own wall times,
   in the rows), per task, over the mean task.
2. Open loop (`reentry.openloop`, `--open-loop`): 10^5 dispersed glider entries on 2
   local workers, the rows written as Parquet parts as the command does. Target:
   under 60 s; reported against the one-process batched kernel (`openloop.fly_table`
   in this process, on a tenth of them, before and after: the load moves), and against
   two plain processes flying a tenth each at once (what two cores give the kernel on
   this machine, Dask or not).
3. What binds at scale, for the README's extrapolation: the client's draws of 10^5
   runs, and its write of one part (a closed-loop chunk of 2 rows; an open-loop chunk
   of 5000).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import Row, best_of, machine_line, print_table
from reentry import montecarlo as mc
from reentry import openloop
from reentry.campaign import Campaign, engine, execute
from reentry.runstore import RunStore, rows_of, table
from simnode.scenario import load

CLOSED = "lunar-return-capsule"
RATE_HZ, PERIOD_S, CHUNK = 10.0, 2.0, 2
N_SERIAL, N_ONE, N_TWO = 6, 6, 12  # runs: each case a dozen seconds or so
OPEN = "etkin-glider-earth"
N_OPEN, OPEN_CHUNK = 100_000, 5000
SCALE_TARGET, OVERHEAD_TARGET, OPEN_TARGET_S = 1.7, 0.05, 60.0


def _dask_campaign(client, c: Campaign, disp, chunk: int, store: RunStore | None = None):
    """(wall s, rows) of one campaign on the client's cluster, after a one-run campaign
    that loads the kernels on the workers (timed apart: `_warm_up`). The rows are
    unpacked from the chunks' tables after the timing."""
    parts = []

    def keep(part):
        if store is not None:
            store.write_part(part)
        parts.append(part)

    t0 = time.perf_counter()
    execute(client, c, disp, chunk, keep)
    wall = time.perf_counter() - t0
    return wall, [r for p in parts for r in rows_of(p)]


def _warm_up(client, c: Campaign, workers: int) -> float:
    """Seconds for every worker's first chunk (one run each): the plugin's kernel load
    and the first run's own start-up, a one-off per worker."""
    t0 = time.perf_counter()
    execute(client, c, mc.draw(workers, 99), 1, lambda part: None)
    return time.perf_counter() - t0


def _local(workers: int, c: Campaign, disp):
    t0 = time.perf_counter()
    with engine(workers=workers) as client:
        start_s = time.perf_counter() - t0
        warm_s = _warm_up(client, c, workers)
        wall, rows = _dask_campaign(client, c, disp, CHUNK)
    return (start_s, warm_s), wall, rows


def _external(c: Campaign, disp):
    """A `dask scheduler` and two `dask worker` processes on loopback."""
    dask = str(Path(sys.executable).with_name("dask"))
    with tempfile.TemporaryDirectory() as tmp:
        sf = Path(tmp) / "scheduler.json"
        procs = [
            subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                 "--scheduler-file", str(sf)],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )
        ]  # fmt: skip
        try:
            t0 = time.perf_counter()
            while not (sf.exists() and sf.stat().st_size):
                time.sleep(0.05)
            addr = json.loads(sf.read_text())["address"]
            for _ in range(2):
                procs.append(
                    subprocess.Popen(
                        [dask, "worker", addr, "--nthreads", "1", "--no-dashboard"],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                    )
                )  # fmt: skip
            with engine(scheduler=addr) as client:
                client.wait_for_workers(2, timeout=120)
                start_s = time.perf_counter() - t0
                warm_s = _warm_up(client, c, 2)
                wall, rows = _dask_campaign(client, c, disp, CHUNK)
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                p.wait(timeout=60)
    return (start_s, warm_s), wall, rows


def _physics(rows: list[dict]) -> list[dict]:
    """The rows in run order, without their wall-clock figures."""
    return [
        {k: v for k, v in r.items() if k != "timing"} for r in sorted(rows, key=lambda r: r["run"])
    ]


def _overhead(wall: float, rows: list[dict], workers: int, chunk: int) -> tuple[float, float]:
    """(overhead per task s, mean task s): the wall time the workers did not spend in
    the runs, per task."""
    busy = sum(r["timing"]["wall_s"] for r in rows)
    tasks = -(-len(rows) // chunk)
    return (wall * workers - busy) / tasks, busy / tasks


def closed_loop(rows_out: list[Row], notes: list[str]) -> None:
    sc = load(CLOSED).with_rate(RATE_HZ)
    c = Campaign(sc, "wingrove", PERIOD_S)
    mc.warm(sc)
    disp = mc.draw(max(N_SERIAL, N_ONE, N_TWO), sc.seed)
    t0 = time.perf_counter()
    serial = [mc.fly(sc, d, PERIOD_S) for d in disp[:N_SERIAL]]
    base = N_SERIAL / (time.perf_counter() - t0)
    rows_out.append(Row(f"serial in-process loop ({N_SERIAL} runs)", base, "runs/s", "baseline"))
    s1, w1, r1 = _local(1, c, disp[:N_ONE])
    s2, w2, r2 = _local(2, c, disp[:N_TWO])
    se, we, re_ = _external(c, disp[:N_TWO])
    one, two, ext = N_ONE / w1, N_TWO / w2, N_TWO / we
    same = all(_physics(x)[:N_SERIAL] == _physics(serial) for x in (r1, r2, re_))
    rows_out += [
        Row(f"LocalCluster, 1 worker ({N_ONE} runs, chunk {CHUNK})", one, "runs/s",
            f"{one / base:.2f}x serial; cluster start {s1[0]:.1f} s, first chunk {s1[1]:.1f} s"),
        Row(f"LocalCluster, 2 workers ({N_TWO} runs)", two, "runs/s",
            f"{two / one:.2f}x 1 worker; cluster start {s2[0]:.1f} s, first chunks {s2[1]:.1f} s",
            f">= {SCALE_TARGET:g}x",
            two / one >= SCALE_TARGET),
        Row("dask scheduler + 2 dask worker processes (loopback)", ext, "runs/s",
            f"{ext / one:.2f}x 1 worker; scheduler + workers up in {se[0]:.1f} s"),
    ]  # fmt: skip
    busy2 = sum(r["timing"]["wall_s"] for r in r2) / (2 * w2)
    notes.append(f"2 local workers: in their runs {busy2:.0%} of the time")
    per_task, task_s = _overhead(w1, r1, 1, CHUNK)
    rows_out.append(
        Row("Dask overhead per task, 1 worker", per_task / task_s, "of a task",
            f"{per_task * 1e3:.0f} ms of a {task_s:.2f} s task",
            f"< {OVERHEAD_TARGET:.0%}", per_task / task_s < OVERHEAD_TARGET)
    )  # fmt: skip
    notes.append(f"closed-loop rows identical to the serial loop's on every engine: {same}")


def open_loop(rows_out: list[Row], notes: list[str]) -> None:
    sc = load(OPEN)
    mc.warm(sc)
    c = Campaign(sc, openloop.MODE, PERIOD_S)
    t0 = time.perf_counter()
    disp = mc.draw(N_OPEN, sc.seed)
    draw_s = time.perf_counter() - t0
    n_base = N_OPEN // 10

    def one_process() -> float:
        t0 = time.perf_counter()
        openloop.fly_table(sc, disp[:n_base])
        return n_base / (time.perf_counter() - t0)

    before = one_process()
    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore(Path(tmp) / "ol")
        store.create(resume=False)
        with engine(workers=2) as client:
            _warm_up(client, c, 2)
            wall, rows = _dask_campaign(client, c, disp, OPEN_CHUNK, store)
        after = one_process()
        two = side_by_side(n_base)
        base = 0.5 * (before + after)
        base_rows = openloop.fly_batch(sc, disp[:n_base])
        t_read, back, _ = best_of(store.read, repeats=1)
        parts = len(store.parts())
        # what the client pays per part, at both chunk sizes
        w_closed, _, _ = best_of(lambda: _write_one(Path(tmp), base_rows[:2]), repeats=5)
        w_open, _, _ = best_of(lambda: _write_one(Path(tmp), base_rows[:OPEN_CHUNK]), repeats=3)
    rate = N_OPEN / wall
    busy = sum(r["timing"]["wall_s"] for r in rows) / (2 * wall)
    rows_out += [
        Row(f"open loop, one process, batched kernel ({n_base} entries)", base, "entries/s",
            f"baseline: the mean of {before:.0f} before and {after:.0f} after the next"),
        Row(f"open loop, {N_OPEN} glider entries, 2 workers, to Parquet", wall, "s",
            f"{rate / base:.2f}x one process ({rate:.0f} entries/s, {parts} parts); "
            f"the workers in their batches {busy:.0%} of the time",
            f"< {OPEN_TARGET_S:g} s", wall < OPEN_TARGET_S),
        Row("open loop, two plain processes side by side (no Dask)", two, "entries/s",
            f"{two / base:.2f}x one process: what two cores give the kernel here; "
            f"Dask's 2 workers {rate / two:.2f}x this"),
        Row(f"client: draw {N_OPEN} runs' dispersions", draw_s, "s"),
        Row("client: write one part of 2 closed-loop rows", w_closed * 1e3, "ms"),
        Row(f"client: write one part of {OPEN_CHUNK} open-loop rows", w_open * 1e3, "ms"),
        Row(f"client: read back {back.num_rows} rows (pyarrow.dataset)", t_read, "s"),
    ]  # fmt: skip
    ok = _physics(rows)[:n_base] == _physics(base_rows)
    notes.append(f"open-loop rows identical to the one-process batch's: {ok}")


# one process flying a batch of open-loop entries, its rate on stdout (the kernels
# loaded and a small batch flown before the timing)
_ONE_BATCH = """
import sys, time
from simnode.scenario import load
from reentry import montecarlo as mc, openloop
sc = load(sys.argv[1]); mc.warm(sc)
d = mc.draw(int(sys.argv[2]), int(sys.argv[3]))
openloop.fly_table(sc, d[:200])
t0 = time.perf_counter()
openloop.fly_table(sc, d)
print(len(d) / (time.perf_counter() - t0))
"""


def side_by_side(n: int) -> float:
    """Entries/s of two plain processes (no Dask) flying n entries each at once: what
    two cores of this machine give the batched kernel."""
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _ONE_BATCH, OPEN, str(n), str(seed)],
            stdout=subprocess.PIPE,
            text=True,
        )
        for seed in (1, 2)
    ]
    return sum(float(p.communicate(timeout=600)[0]) for p in procs)


_WRITES = iter(range(10**9))


def _write_one(tmp: Path, rows: list[dict]) -> None:
    store = RunStore(tmp / f"w{next(_WRITES)}")
    store.create(resume=False)
    store.write_part(table(rows))


def main() -> None:
    print(machine_line())
    rows: list[Row] = []
    notes: list[str] = []
    closed_loop(rows, notes)
    open_loop(rows, notes)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    notes.append(
        f"closed loop: {CLOSED} at {RATE_HZ:g} Hz, a command every {PERIOD_S:g} s; "
        f"the machine is shared: the load (everyone's) {load} at the end, the first line's "
        "at the start; above 2, the workers do not have the two cores, and the ratios say so"
    )
    print_table("Monte Carlo campaigns on Dask", rows, notes)


if __name__ == "__main__":
    main()
