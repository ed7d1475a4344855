"""Compile (or load from numba's cache) the kernels the sim node and the guidance
predictor run, once, ahead of their first use.

    python -m reentry.warm        (make install runs it)

On a fresh install the first compile takes about 20 s on these machines (the
force evaluations are inlined into the step: simnode/physics/__init__.py and
integrate.py say why); after it, each process loads them in about 0.3 s.
Without this the first `make demo`, or the first test of a node, pays the
compile in every node that starts at once.

It also byte-compiles this project's packages. An editable install writes no
.pyc, and where PYTHONDONTWRITEBYTECODE is set (it is on these machines) no
import does either: every process would compile the project's sources again,
a tenth of a second and more of each node's start.
"""

from __future__ import annotations

import compileall
import importlib.util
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


PACKAGES = (
    "contract",
    "simnode",
    "guidance_node",
    "pilot_node",
    "pilot_console",
    "flightlog",
    "reentry",
)


def byte_compile(packages=PACKAGES) -> bool:
    """Write the .pyc of every module of these packages (compileall writes them
    whatever PYTHONDONTWRITEBYTECODE says); False if one did not compile."""
    ok = True
    for name in packages:
        spec = importlib.util.find_spec(name)
        for folder in spec.submodule_search_locations or ():
            ok &= bool(compileall.compile_dir(folder, quiet=1))
    return ok


def main() -> int:
    t0 = time.perf_counter()
    if not byte_compile():
        print("byte-compiling the packages: one failed (above)", file=sys.stderr)
        return 1
    print("physics kernels: compiling, or loading from the cache ...", file=sys.stderr, flush=True)
    warm(load("etkin-glider-earth"))
    print(f"physics kernels: ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
