"""`reentry montecarlo`: a campaign of dispersed runs on Dask, its files, its table.

    reentry montecarlo SCENARIO --runs N [--workers K | --scheduler tcp://HOST:8786]
                       [--chunk M] [--out DIR [--resume]] [--open-loop] [--json]
    reentry montecarlo --summary DIR [--json]

The runs (`reentry.montecarlo.fly`, or `reentry.openloop` with --open-loop) go out in
chunks to a LocalCluster of K single-threaded workers (default one per core) or to a
running cluster (`reentry.campaign`). With --out the client writes each finished chunk
into DIR/runs/ (Parquet), then DIR/summary.json (the settings, the versions, the
percentiles) and DIR/campaign.png; the table printed and --json are read back from
those files. Ctrl-C stops the workers and keeps every finished chunk; --resume flies
only the runs missing from DIR/runs/. --summary DIR prints the table again from the
files.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
import time
from pathlib import Path

import pyarrow as pa

from guidance_node.cli import dumps
from reentry import campaign_picture, openloop
from reentry import montecarlo as mc
from reentry.campaign import Campaign, EngineError, default_chunk, engine, execute, has_dashboard
from reentry.runstore import RunStore, StoreError, rows_of, versions
from simnode.scenario import ScenarioError, load


def add_args(ap) -> None:
    ap.add_argument(
        "scenario", nargs="?", help="scenario file or preset name (see `reentry scenarios`)"
    )
    ap.add_argument("--runs", type=int, help="number of dispersed runs")
    ap.add_argument(
        "--mode",
        choices=mc.MODES,
        help="guidance: wingrove (the default: footprint + constant-trim steering) or "
        "predictor-corrector (bank profile corrected every cycle)",
    )
    ap.add_argument(
        "--open-loop",
        action="store_true",
        help="no guidance: each run holds the scenario's trim (plus its α bias) through "
        "its world, flown in batches by the batched kernel at the 2 s guidance step",
    )
    ap.add_argument(
        "--seed", type=int, help="dispersion seed (default the scenario's [dispersions] seed)"
    )
    ap.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object (settings, summary, per-run table)",
    )
    ap.add_argument(
        "--out",
        metavar="DIR",
        help="write the runs (DIR/runs/, Parquet, a part per finished chunk), "
        "DIR/summary.json and DIR/campaign.png",
    )
    ap.add_argument(
        "--resume", action="store_true", help="fly only the runs missing from DIR/runs/"
    )
    ap.add_argument("--summary", metavar="DIR", help="print the table of a campaign from its files")
    where = ap.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        help="a LocalCluster of this many single-threaded workers (default one per core)",
    )
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="join a running Dask cluster (`dask scheduler`, `dask worker tcp://HOST:8786`)",
    )
    ap.add_argument(
        "--chunk",
        type=int,
        help="runs per task (default a few seconds of work: 2 closed-loop runs, 5000 "
        "open-loop ones)",
    )
    ap.add_argument(
        "--png",
        metavar="OUT",
        help="draw the landing dispersion map: the landings with their 1σ and 2σ "
        "ellipses and the 5 km requirement circle, and a close-up beside it when they "
        "are small on that scale",
    )
    ap.add_argument(
        "--color-by",
        choices=mc.COLOR_BY_CHOICES,
        help="colour the --png map's points by outcome (default) or by one dispersion of "
        "the run: density (the density factor), wind (its speed), alpha_bias (α flown "
        "minus commanded) or fpa (the entry flight-path angle's offset), with a colour bar",
    )
    ap.add_argument(
        "--guidance-period-s",
        type=float,
        default=2.0,
        help="sim time between guidance commands (default 2 s)",
    )
    ap.add_argument(
        "--rate-hz",
        type=float,
        help="the sim's control rate (default the scenario's, as the sim node)",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress line on stderr")


def _fail(msg: str, code: int = 2) -> int:
    print(f"reentry: {msg}", file=sys.stderr)
    return code


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _refusal(args) -> str | None:
    """What is wrong with the arguments of a campaign, or None."""
    if args.scenario is None:
        return "give a SCENARIO (or --summary DIR)"
    if args.runs is None:
        return "--runs N: how many runs"
    checks = (
        (args.mode is not None and args.mode not in mc.IMPLEMENTED_MODES, mc.refusal(args.mode)),
        (
            args.open_loop and args.mode is not None,
            f"--open-loop flies no guidance: --mode {args.mode} has nothing to steer",
        ),
        (args.runs < 1, f"--runs {args.runs}: at least 1"),
        (args.workers is not None and args.workers < 1, f"--workers {args.workers}: at least 1"),
        (args.chunk is not None and args.chunk < 1, f"--chunk {args.chunk}: at least 1"),
        (
            not (math.isfinite(args.guidance_period_s) and args.guidance_period_s > 0),
            f"--guidance-period-s {args.guidance_period_s}: a number > 0",
        ),
        (args.seed is not None and args.seed < 0, f"--seed {args.seed}: a whole number ≥ 0"),
        (
            args.color_by is not None and not args.png,
            f"--color-by {args.color_by}: colours the --png map; give --png OUT too",
        ),
        (args.resume and not args.out, "--resume: give the campaign's --out DIR"),
    )
    return next((msg for bad, msg in checks if bad), None)


def settings(sc, runs: int, seed: int, mode: str, period_s: float) -> dict:
    """What fixes a campaign's rows: a resumed campaign must have the same (but --runs,
    which may grow: run i depends on the seed and i only)."""
    return {
        "scenario": sc.name,
        "scenario_sha256": hashlib.sha256(sc.toml_text.encode()).hexdigest(),
        "runs": runs,
        "seed": seed,
        "mode": mode,
        "guidance_period_s": period_s,
        "rate_hz": sc.rate_hz,
        "dispersions": mc.BOUNDS.to_dict(),
    }


def _resumable(store: RunStore, mine: dict) -> str | None:
    """Why the campaign in store cannot be resumed with these settings, or None."""
    theirs = store.read_summary().get("settings", {})
    differ = [k for k in mine if k != "runs" and theirs.get(k) != mine[k]]
    if differ:
        return (
            f"--resume: {store.root} holds a campaign with other settings "
            f"({', '.join(f'{k} {theirs.get(k)!r}' for k in differ)})"
        )
    done = store.done_runs()
    if done and max(done) >= mine["runs"]:
        return f"--resume --runs {mine['runs']}: {store.root} holds run {max(done)} already"
    return None


def main(args) -> int:
    if args.summary:
        return summary_main(args)
    why = _refusal(args)
    if why:
        return _fail(why)
    try:
        sc = load(args.scenario).with_rate(args.rate_hz)
    except ScenarioError as e:
        return _fail(str(e))
    mode = openloop.MODE if args.open_loop else (args.mode or mc.MODES[0])
    seed = sc.seed if args.seed is None else args.seed
    mine = settings(sc, args.runs, seed, mode, args.guidance_period_s)
    store = RunStore(Path(args.out)) if args.out else None
    try:
        if store is not None:
            store.create(args.resume)
            why = _resumable(store, mine) if args.resume else None
            if why:
                return _fail(why)
    except StoreError as e:
        return _fail(str(e))
    return _campaign(args, sc, mine, store)


def _engine_doc(args, chunk: int) -> dict:
    return {"workers": args.workers, "scheduler": args.scheduler, "chunk": chunk}


def _campaign(args, sc, mine: dict, store: RunStore | None) -> int:
    """Fly the missing runs, then write and print the result."""
    t0 = time.perf_counter()
    c = Campaign(sc, mine["mode"], args.guidance_period_s)
    chunk = args.chunk or default_chunk(c)
    done = store.done_runs() if store is not None else set()
    todo = [d for d in mc.draw(mine["runs"], mine["seed"]) if d.run not in done]
    kept: list = []  # the chunks' tables, without --out
    bar = mc.Progress(mine["runs"], enabled=not args.no_progress, done=len(done))
    doc = {"status": "running", "settings": mine, "engine": _engine_doc(args, chunk)}
    doc.update(versions=versions(), scenario_toml=sc.toml_text)
    if store is not None:
        store.write_summary(doc)

    def on_part(part):
        if store is not None:
            store.write_part(part)
        else:
            kept.append(part)
        bar.advance_by(len(part), part.column("miss_m").to_pylist())

    workers = args.workers or cores()
    try:
        with engine(None if args.scheduler else workers, args.scheduler) as client:
            if has_dashboard() and not args.no_progress:
                print(f"dask dashboard: {client.dashboard_link}", file=sys.stderr)
            workers = len(client.scheduler_info().get("workers", {})) or workers
            bar.start()
            execute(client, c, todo, chunk, on_part)
    except KeyboardInterrupt:
        bar.close()
        return _interrupted(store, doc, bar.n, mine["runs"])
    except EngineError as e:
        bar.close()
        return _fail(str(e), 1)
    bar.close()
    if store is not None:
        rows = store.rows()
    else:
        rows = rows_of(pa.concat_tables(kept).sort_by("run")) if kept else []
    res = mc.assemble(
        sc, rows, mine["seed"], args.guidance_period_s, mine["mode"], mc.BOUNDS, workers, t0
    )
    if store is not None:
        flown = len(todo)
        doc.update(status="complete", runs_flown=flown, runs_per_s=flown / res["wall_s"])
        store.write_summary({**doc, "result": _header(res)})
        campaign_picture.draw_png(res, str(store.picture_path), sc)
    return _report(args, res)


def _header(res: dict) -> dict:
    """The result without its per-run table (that is DIR/runs/)."""
    return {k: v for k, v in res.items() if k != "runs"}


def _interrupted(store: RunStore | None, doc: dict, n: int, total: int) -> int:
    if store is None:
        return _fail(f"interrupted: {n} of {total} runs flown, not kept (no --out DIR)", 130)
    store.write_summary({**doc, "status": "interrupted"})
    n = len(store.done_runs())
    return _fail(
        f"interrupted: {n} of {total} runs are in {store.runs_dir}; the same command "
        f"with --resume flies the other {total - n}",
        130,
    )


def _report(args, res: dict) -> int:
    if args.png:
        try:
            mc.draw_png(res, args.png, args.color_by or "outcome")
        except OSError as e:
            return _fail(f"--png {args.png}: {e}")
    if args.json:
        print(dumps(res))
    elif res["destination"] is None:
        mc._print_landings(res)
    else:
        mc._print(res)
    return 0


def summary_main(args) -> int:
    """`--summary DIR`: the table again, from DIR/summary.json and DIR/runs/."""
    store = RunStore(Path(args.summary))
    try:
        doc = store.read_summary()
        rows = store.rows()
    except StoreError as e:
        return _fail(str(e))
    if "result" not in doc:
        status = doc.get("status", "unknown")
        return _fail(
            f"--summary {args.summary}: the campaign is {status} ({len(rows)} of "
            f"{doc.get('settings', {}).get('runs', '?')} runs in {store.runs_dir}); "
            "finish it with --resume"
        )
    if not rows:
        return _fail(f"--summary {args.summary}: no runs in {store.runs_dir}")
    res = {**doc["result"], "runs": rows, "n_runs": len(rows)}
    res["summary"] = (
        mc.summarize(rows) if res["destination"] is not None else mc.summarize_landings(rows)
    )
    return _report(args, res)
