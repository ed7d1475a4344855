"""Generated scenarios flown closed loop: completion, misses, limits (`python -m bench scenarios`).

`reentry.scenariogen.generate(seed)` for seeds 0..N-1 (N = $BENCH_SCENARIOS_N,
default 300), each flown by the autopilot in lockstep at 10 Hz in process
(`reentry.closedloop`, the nodes' objects), the guidance mode alternating
with the seed (even: wingrove, odd: predictor-corrector), over
$BENCH_SCENARIOS_WORKERS processes (default 2). It prints:

- completion: every run must end as a flight ends (no abort, no hang, no
  numerical error) with the pilot never holding for want of guidance;
- for destinations inside the footprint: miss p50 / p95 / max by steering
  (alpha_bank: the glider and lifting bodies; bank_only: capsules) and mode,
  and the share within the target (1 km; 5 km);
- for destinations outside: the reasons guidance gave and how far the landing is;
- runs over a limit, and whether guidance had said no valid trim kept it.

Each failing run's scenario file is written to out/bench-scenarios/ with the
reason, for `reentry run FILE --clock lockstep --rate-hz 10 --pilot autopilot`.
"""

from __future__ import annotations

import collections
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

OUT = Path("out/bench-scenarios")
MODES = ("wingrove", "predictor-corrector")
TARGET_SHARE = {"alpha_bank": 0.98, "bank_only": 0.95}


def mode_of(seed: int) -> str:
    return MODES[seed % 2]


def _one(seed: int) -> dict:
    from dataclasses import asdict

    from reentry import scenariogen

    g = scenariogen.generate(seed)
    try:
        r = scenariogen.fly(g, mode_of(seed))
    except Exception as e:  # noqa: BLE001 - a crash is a result to report
        return {
            "seed": seed,
            "error": f"{type(e).__name__}: {e}",
            "toml": g.toml,
            "vehicle": g.vehicle,
            "kind": g.kind,
        }
    return {**asdict(r), "failure": r.failure, "toml": g.toml}


def _pct(xs, q):
    return float(np.percentile(xs, q)) if xs else float("nan")


def main(n: int | None = None, workers: int | None = None) -> list[dict]:
    n = int(os.environ.get("BENCH_SCENARIOS_N", "300")) if n is None else n
    workers = int(os.environ.get("BENCH_SCENARIOS_WORKERS", "2")) if workers is None else workers
    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows: list[dict] = []
    with ProcessPoolExecutor(max_workers=workers) as ex:
        for i, row in enumerate(ex.map(_one, range(n)), 1):
            rows.append(row)
            if i % max(1, n // 20) == 0 or i == n:
                el = time.perf_counter() - t0
                print(
                    f"  {i}/{n} flown, {i / el:.2f} runs/s, ETA {(n - i) * el / i:.0f} s",
                    file=sys.stderr,
                    flush=True,
                )
    errors = [r for r in rows if "error" in r]
    ok = [r for r in rows if "error" not in r]
    complete = [r for r in ok if r["complete"] and not r["pilot_holding_steps"]]
    print(
        f"{n} scenarios in {time.perf_counter() - t0:.0f} s ({workers} workers): "
        f"{len(complete)} complete ({100 * len(complete) / max(1, n):.1f} %), "
        f"{len(errors)} raised"
    )
    print("outcomes:", dict(collections.Counter(r["outcome"] for r in ok)))
    print("\ninside the footprint: miss by steering and mode")
    print(
        f"  {'steering':<11} {'mode':<20} {'runs':>5} {'p50 km':>8} {'p95 km':>8} "
        f"{'max km':>8} {'within target':>14}"
    )
    table = {}
    for steering in ("alpha_bank", "bank_only"):
        for mode in MODES:
            sel = [
                r
                for r in ok
                if r["kind"] == "inside"
                and r["steering"] == steering
                and r["mode"] == mode
                and r["miss_m"] is not None
            ]
            miss = [r["miss_m"] / 1000 for r in sel]
            share = (sum(bool(r["within_target"]) for r in sel) / len(sel)) if sel else float("nan")
            table[(steering, mode)] = (
                len(sel),
                _pct(miss, 50),
                _pct(miss, 95),
                max(miss) if miss else float("nan"),
                share,
            )
            print(
                f"  {steering:<11} {mode:<20} {len(sel):>5} {_pct(miss, 50):>8.2f} "
                f"{_pct(miss, 95):>8.2f} {max(miss) if miss else float('nan'):>8.2f} "
                f"{100 * share:>12.1f} %  (target {100 * TARGET_SHARE[steering]:.0f} %)"
            )
    outside = [r for r in ok if r["kind"] == "outside"]
    print(
        f"\noutside the footprint: {len(outside)} runs; reasons given (cycles): "
        f"{dict(sum((collections.Counter(r['reasons']) for r in outside), collections.Counter()))}"
    )
    om = [r["miss_m"] / 1000 for r in outside if r["miss_m"] is not None]
    if om:
        print(f"  landing to destination km: p50 {_pct(om, 50):.0f}, p95 {_pct(om, 95):.0f}")
    over = [r for r in ok if r["limits_exceeded"]]
    print(
        f"\nover a limit: {len(over)} runs, "
        f"{sum(not r['limits_foreseen'] for r in over)} not foreseen by guidance"
    )
    failures = [r for r in rows if "error" in r or r.get("failure")]
    for r in failures:
        why = r.get("error") or r["failure"]
        (OUT / f"gen-{r['seed']}.toml").write_text(f"# bench scenarios: {why}\n" + r["toml"])
    (OUT / "results.json").write_text(
        json.dumps([{k: v for k, v in r.items() if k != "toml"} for r in rows], indent=1)
    )
    print(
        f"\n{len(failures)} failing runs; their scenario files in {OUT}/ "
        f"(and every row in {OUT}/results.json)"
    )
    by = collections.Counter(
        (r.get("vehicle"), (r.get("error") or r["failure"]).split(":")[0]) for r in failures
    )
    for (veh, why), k in sorted(by.items(), key=lambda kv: -kv[1]):
        print(f"  {k:>4}  {veh:<15} {why}")
    return rows


if __name__ == "__main__":
    main()
