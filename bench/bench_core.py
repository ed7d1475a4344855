"""The physics core against a baseline commit, in one run: the cold compile of the
kernels and the cost of one step.

The baseline is another commit's tree (default: BENCH_CORE_BASELINE, else
f573ca4, the tree before the layers and the physics core were reorganised),
extracted with `git archive`. Each tree runs in its own subprocess with an empty
numba cache (NUMBA_CACHE_DIR), so that the first call of `advance` compiles every
kernel it inlines; the same process then times `advance` on the lecture glider at
the sim's 0.01 s step: inside the compiled loop (nsteps large) and per call from
Python (nsteps = 1, as the sim node's tick does). The trees alternate, twice each;
the best of each is kept, and the ratios current / baseline are printed (< 1 is
faster). A ratio near 1 is the target: a change of structure costs nothing.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = os.environ.get("BENCH_CORE_BASELINE", "f573ca4")
ROUNDS = 2

PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from simnode.physics.integrate import SCRATCH_SHAPE, advance
from simnode.physics.layout import K_NEV, K_OUTCOME, OUT_FLYING
from simnode.scenario import load
sc = load("etkin-glider-earth")
m = sc.model
p = m.params()
ev = np.zeros((64, 3))
w = np.empty(SCRATCH_SHAPE)

def fresh():
    x, a, c, k = (np.array(v, float) for v in sc.initial())
    return x, a, c, k

x, a, c, k = fresh()
advance(x, a, c, k, p, m.lnrho, m.aero, 0.01, 1, ev, w)
cold = time.perf_counter() - t0

def loop(n):
    best = float("inf")
    for _ in range(5):
        x, a, c, k = fresh()
        t = time.perf_counter()
        done = 0
        while done < n and k[K_OUTCOME] == OUT_FLYING:
            k[K_NEV] = 0
            done += advance(x, a, c, k, p, m.lnrho, m.aero, 0.01, n - done, ev, w)
        best = min(best, (time.perf_counter() - t) / max(done, 1))
    return best

def per_call(n):
    best = float("inf")
    for _ in range(5):
        x, a, c, k = fresh()
        t = time.perf_counter()
        for _ in range(n):
            k[K_NEV] = 0
            advance(x, a, c, k, p, m.lnrho, m.aero, 0.01, 1, ev, w)
        best = min(best, (time.perf_counter() - t) / n)
    return best

print(json.dumps({"cold_s": cold, "step_us": loop(20000) * 1e6,
                  "call_us": per_call(5000) * 1e6}))
"""


def _tree(commit: str, into: Path) -> Path:
    """The files of `commit` under `into` (git archive), or None if git cannot."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], capture_output=True)
    if archive.returncode != 0:
        return None
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def _probe(tree: Path) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1")
        r = subprocess.run(
            [sys.executable, "-c", PROBE],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
            timeout=900,
        )
    if r.returncode != 0:
        raise RuntimeError(f"probe in {tree} failed: {r.stderr[-800:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    print(
        f"physics core: this tree against {BASELINE} (cold compile with an empty cache, "
        f"then the step), {ROUNDS} rounds alternating, best of each"
    )
    with tempfile.TemporaryDirectory() as tmp:
        base = _tree(BASELINE, Path(tmp))
        if base is None:
            print(f"  baseline {BASELINE}: not in this repository's history; skipped")
            return
        runs = {"this tree": [], BASELINE: []}
        t0 = time.perf_counter()
        for i in range(ROUNDS):
            for name, tree in (("this tree", ROOT), (BASELINE, base)):
                runs[name].append(_probe(tree))
                print(
                    f"  round {i + 1}/{ROUNDS} {name}: done ({time.perf_counter() - t0:.0f} s)",
                    flush=True,
                )
    best = {n: {k: min(r[k] for r in rs) for k in rs[0]} for n, rs in runs.items()}
    cur, ref = best["this tree"], best[BASELINE]
    rows = (
        ("cold compile (s)", "cold_s"),
        ("step inside the loop (us)", "step_us"),
        ("step per call from Python (us)", "call_us"),
    )
    print(f"  {'':34s}{'this tree':>12s}{BASELINE:>12s}{'ratio':>9s}")
    for label, key in rows:
        print(f"  {label:34s}{cur[key]:12.3f}{ref[key]:12.3f}{cur[key] / ref[key]:9.3f}")


if __name__ == "__main__":
    main()
