"""Compile (or load from numba's cache) the kernels the sim node and the guidance
predictor run, once, ahead of their first use.

    python -m reentry.warm        (make install runs it)

On a fresh install the first compile takes about 20 s on these machines (the
force evaluations are inlined into the step: simnode/physics/__init__.py and
integrate.py say why); after it, each process loads them in about 0.3 s.
Without this the first `make demo`, or the first test of a node, pays the
compile in every node that starts at once.
"""

from __future__ import annotations

import sys
import time

from guidance_node.footprint import footprint
from guidance_node.predictor import Predictor, initial_state
from simnode.scenario import load
from simnode.sim.simulation import Simulation


def warm(scenario) -> None:
    """Step the sim once, run one prediction and one footprint: every kernel on their
    paths (the footprint's raster fill is one of guidance's own)."""
    Simulation(scenario).tick()
    pr = Predictor(scenario)
    pr.predict(initial_state(scenario), [(scenario.alpha_deg, scenario.bank_deg)])
    footprint(pr, n_alpha=3, n_bank=3)


def main() -> int:
    t0 = time.perf_counter()
    print("physics kernels: compiling, or loading from the cache ...", file=sys.stderr, flush=True)
    warm(load("etkin-glider-earth"))
    print(f"physics kernels: ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
