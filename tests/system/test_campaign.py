"""Monte Carlo campaigns on Dask, as users run them: `reentry montecarlo` in its own
process, on a LocalCluster of real worker processes or on a `dask scheduler` with `dask
worker` processes started here on loopback (the multi-host set-up on one machine), the
files in DIR read back with pyarrow.

Kept short: tens of runs of the capsule at 5 Hz with a command every 20 s (half a second
a run), or of utia-transition, which has no destination (each run holds the trim,
0.25 s a run).
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pyarrow.dataset as pads
import pytest
from distributed import Client

from reentry import campaign, montecarlo_cli, openloop
from reentry import montecarlo as mc
from reentry.runstore import TIMING_COLUMNS, RunStore
from simnode.scenario import load
from tests.conftest import BIN, default_sigint
from tests.system.conftest import Output, until, wait_for

pytestmark = pytest.mark.system

FAST = ["--rate-hz", "5", "--guidance-period-s", "20"]
ENV = dict(os.environ, PYTHONUNBUFFERED="1")


def in_process(*argv) -> int:
    """The command in this process (its imports paid once): for what needs no cluster,
    or one of a test's campaigns."""
    ap = argparse.ArgumentParser()
    montecarlo_cli.add_args(ap)
    return montecarlo_cli.main(ap.parse_args(list(argv)))


def reentry(*argv, timeout=240):
    return subprocess.run(
        [BIN, "montecarlo", *argv], capture_output=True, text=True, timeout=timeout, env=ENV
    )


def physics(path: Path):
    """The table of DIR/runs without its wall-clock columns, as one pyarrow table."""
    t = pads.dataset(path / "runs", format="parquet").to_table().sort_by("run")
    return t.drop_columns(list(TIMING_COLUMNS))


def _physics_rows(rows):
    return [{k: v for k, v in r.items() if k != "timing"} for r in rows]


def test_the_rows_are_the_same_for_any_workers_and_chunk(tmp_path, capsys):
    """1 worker with a run a task against 2 workers with 7: the same rows, run for run;
    each chunk one Parquet part; summary.json, the picture and --summary agree."""
    a, b = tmp_path / "a", tmp_path / "b"
    ra = reentry("lunar-return-capsule", "--runs", "8", *FAST, "--workers", "1", "--chunk", "1",
                 "--out", str(a), "--json")  # fmt: skip
    assert ra.returncode == 0, ra.stderr
    # progress off a terminal: a line at every tenth, done/total, runs/s and the ETA
    last = [ln for ln in ra.stderr.splitlines() if ln.startswith("montecarlo: ")][-1]
    assert last.startswith("montecarlo: 8/8 runs, ") and " runs/s, eta 0 s" in last, ra.stderr
    assert in_process("lunar-return-capsule", "--runs", "8", *FAST, "--workers", "2",
                      "--chunk", "7", "--out", str(b), "--no-progress") == 0  # fmt: skip
    assert len(list((a / "runs").glob("part-*.parquet"))) == 8
    assert len(list((b / "runs").glob("part-*.parquet"))) == 2
    ta, tb = physics(a), physics(b)
    assert ta.num_rows == 8 and ta.column("run").to_pylist() == list(range(8))
    assert ta.equals(tb)
    # the draws are today's: run i's dispersion from (seed 0, i)
    assert ta.column("density_factor").to_pylist() == [d.density_factor for d in mc.draw(8, 0)]
    # the JSON printed is the table read back (the rows the workers returned, through the files)
    out = json.loads(ra.stdout)
    assert out["runs"] == RunStore(a).rows() and out["workers"] == 1
    doc = json.loads((b / "summary.json").read_text())
    assert doc["status"] == "complete" and doc["engine"]["chunk"] == 7
    assert doc["versions"]["physics"] and doc["versions"]["distributed"] == "2026.8.0"
    assert doc["result"]["summary"] == out["summary"]
    assert doc["result"]["workers"] == 2
    assert (b / "campaign.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()
    assert in_process("--summary", str(b)) == 0
    text = capsys.readouterr().out
    assert "runs                8," in text and "miss                p50" in text


def _dask(*argv):
    return subprocess.Popen(
        [str(Path(sys.executable).with_name("dask")), *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=ENV,
    )


@pytest.fixture
def cluster(tmp_path):
    """A `dask scheduler` and two `dask worker` processes (no nanny: a killed worker
    stays dead) on loopback; yields the scheduler's address and the Popens."""
    sf = tmp_path / "scheduler.json"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                   "--scheduler-file", str(sf))]  # fmt: skip
    try:
        wait_for(lambda: sf.exists() and sf.stat().st_size > 0, 60, "the scheduler file")
        addr = json.loads(sf.read_text())["address"]
        for i in range(2):
            procs.append(_dask("worker", addr, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                               "--name", f"w{i}"))  # fmt: skip
        yield addr, procs
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


def test_a_killed_worker_loses_no_run_and_doubles_none(cluster, tmp_path):
    """The campaign on a separate scheduler; one worker SIGKILLed while the scheduler
    shows it processing a chunk: that chunk's runs are flown by the other worker, and
    every run is in the table exactly once, as it is flown in this process."""
    addr, _ = cluster
    out = tmp_path / "out"
    with Client(addr, timeout=30, set_as_default=False) as watch:
        watch.wait_for_workers(2, timeout=90)
        run = subprocess.Popen(
            [BIN, "montecarlo", "utia-transition", "--runs", "12", "--rate-hz", "10",
             "--chunk", "4", "--scheduler", addr, "--out", str(out), "--no-progress"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
        )  # fmt: skip
        try:

            def busy():
                for w, keys in watch.processing().items():
                    if any(str(k).startswith("montecarlo-runs-") for k in keys):
                        return w, [str(k) for k in keys]
                return None

            worker, keys = wait_for(busy, 120, "a chunk processing on a worker")
            pid = watch.run(os.getpid, workers=[worker])[worker]
            os.kill(pid, signal.SIGKILL)
            stdout, stderr = run.communicate(timeout=180)
        finally:
            if run.poll() is None:
                run.kill()
    assert run.returncode == 0, stderr
    t = pads.dataset(out / "runs", format="parquet").to_table()
    runs = sorted(t.column("run").to_pylist())
    assert runs == list(range(12))  # each exactly once
    # the killed worker's chunk, flown again elsewhere: the same rows as in this process
    first, last = (int(x) for x in keys[0].split("-")[2:4])
    sc = load("utia-transition").with_rate(10.0)
    rows = {r["run"]: r for r in RunStore(out).rows()}
    for d in mc.draw(12, sc.seed)[first : last + 1]:
        mine = mc.fly(sc, d)
        assert {k: v for k, v in rows[d.run].items() if k != "timing"} == {
            k: v for k, v in mine.items() if k != "timing"
        }


def test_ctrl_c_keeps_the_finished_chunks_and_resume_flies_the_rest(tmp_path, capsys):
    """Ctrl-C at the terminal (SIGINT to the whole process group): one line, exit 130,
    whole parts only; --resume flies the missing runs only, and the table is complete.
    While it runs, the Dask dashboard answers at the address it printed (bokeh, a test
    dependency, is there)."""
    out = tmp_path / "out"
    argv = ["utia-transition", "--runs", "24", "--rate-hz", "10", "--chunk", "2",
            "--workers", "1", "--out", str(out)]  # fmt: skip
    p = subprocess.Popen(
        [BIN, "montecarlo", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=ENV,
        start_new_session=True,
        preexec_fn=default_sigint,
    )
    err = Output(p.stderr)
    try:
        url = until(lambda: err.find(r"^dask dashboard: (http://\S+)"), 60, 0.1)
        assert url, err.text()
        with urllib.request.urlopen(url, timeout=20) as page:
            assert page.status == 200 and b"Dask" in page.read()
        wait_for(lambda: len(list((out / "runs").glob("part-*.parquet"))) >= 2, 120, "2 parts")
        os.killpg(p.pid, signal.SIGINT)
        p.wait(timeout=60)
        stderr = err.all()
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("reentry: interrupted: ") and "--resume" in last, stderr
    done = len(RunStore(out).done_runs())
    assert 4 <= done < 24 and f"{done} of 24 runs" in last
    assert not list((out / "runs").glob(".*"))  # no half-written part left behind
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert in_process("--summary", str(out)) == 2  # not finished: says so
    r = reentry(*argv, "--resume", "--no-progress")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "summary.json").read_text())
    assert doc["status"] == "complete" and doc["runs_flown"] == 24 - done
    assert sorted(RunStore(out).done_runs()) == list(range(24))
    # a fresh campaign into a DIR with runs is refused, and so is a resume with other settings
    capsys.readouterr()
    assert in_process(*argv, "--no-progress") == 2
    assert capsys.readouterr().err.strip().endswith("or another DIR")
    assert in_process(*argv, "--resume", "--seed", "5") == 2
    assert "other settings (seed 0)" in capsys.readouterr().err


def test_a_bad_scheduler_address_is_one_line_within_10_s(capsys):
    addr = "tcp://127.0.0.1:9"  # nothing listens there
    t0 = time.monotonic()
    r = reentry("utia-transition", "--runs", "2", "--scheduler", addr, timeout=60)
    took = time.monotonic() - t0
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"reentry: --scheduler {addr}: no Dask "), lines
    assert took < 10.0, took
    for bad in ("nonsense://nowhere", "127.0.0.1:8786"):
        assert in_process("utia-transition", "--runs", "2", "--scheduler", bad) == 1
        assert capsys.readouterr().err.splitlines() == [
            f"reentry: --scheduler {bad}: expected tcp://HOST:PORT (or tls://HOST:PORT), "
            "the address `dask scheduler` prints"
        ]


def test_open_loop(tmp_path, capsys):
    """--open-loop: the batched kernel's rows, in chunks on a worker as in one batch
    here; the landing dispersion from the files."""
    out = tmp_path / "ol"
    assert in_process("etkin-glider-earth", "--runs", "300", "--open-loop", "--workers", "1",
                      "--chunk", "64", "--out", str(out), "--no-progress") == 0  # fmt: skip
    assert "open loop: each run holds the scenario's trim" in capsys.readouterr().out
    assert in_process("etkin-glider-earth", "--runs", "3", "--open-loop", "--mode", "wingrove") == 2
    assert capsys.readouterr().err.splitlines() == [
        "reentry: --open-loop flies no guidance: --mode wingrove has nothing to steer"
    ]
    assert len(list((out / "runs").glob("part-*.parquet"))) == 5
    sc = load("etkin-glider-earth")
    here = openloop.fly_batch(sc, mc.draw(300, sc.seed))
    got = RunStore(out).rows()
    assert [g["run"] for g in got] == list(range(300))
    assert _physics_rows(got) == _physics_rows(here)
    doc = json.loads((out / "summary.json").read_text())
    assert doc["settings"]["mode"] == "open-loop" and doc["result"]["destination"] is None
    assert doc["result"]["summary"]["landing"]["runs"] == 300


def test_a_worker_with_other_physics_refuses_the_campaign(monkeypatch, capsys):
    """The client's physics hash differs from the worker's (another install on a host):
    the worker refuses the chunk, the command says so in one line, exit 1."""
    monkeypatch.setattr(campaign, "sources_digest", lambda: "0" * 16)
    assert in_process("utia-transition", "--runs", "2", "--workers", "1", "--no-progress") == 1
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("reentry: worker tcp://127.0.0.1:") and line.endswith(
        f"the campaign {'0' * 16}: install the same reentry on every host"
    )
