"""The plain-Python scipy baseline of bench_physics, run in a subprocess of it.

    NUMBA_DISABLE_JIT=1 python -m bench.scipy_pure

With NUMBA_DISABLE_JIT=1, numba's @njit returns the Python function itself,
so `simnode.physics` (deriv, to_flight, the atmosphere and aero tables) runs
as ordinary Python: the very same source the compiled kernel is built from,
as a user would otherwise write it for scipy. This has to be set before
numba is first imported, hence a process of its own (bench_physics, in the
parent, needs the compiled kernels).

solve_ivp is called through `bench.bench_physics.solve_scipy`, with the same
problem, tolerances and terminal events as the compiled-rhs baseline there.
Each solver is timed once; only if that run is under REPEAT_BELOW_S is it
repeated (best of REPEATS), so the run stays short whatever the speed.

Prints one JSON line: {"jit_disabled": bool, "rhs_type": str,
"RK45"|"DOP853": {t, times, steps, nfev, outcome, t_end, x}}.
Not a benchmark module itself (not named bench_*).
"""

from __future__ import annotations

import json
import os
import sys
import time

REPEAT_BELOW_S = 1.0
REPEATS = 3


def main() -> int:
    if os.environ.get("NUMBA_DISABLE_JIT") != "1":
        print("bench.scipy_pure: run with NUMBA_DISABLE_JIT=1", file=sys.stderr)
        return 2
    # imported here, after the check: numba reads NUMBA_DISABLE_JIT on import
    from bench.bench_physics import DOP853_RTOL, RK45_RTOL, Problem, _atol, _scipy_end, solve_scipy
    from simnode.physics import dynamics
    from simnode.physics.layout import A_ALPHA, A_BANK, K_ATTACHED, OUTCOME_NAMES

    pb = Problem()
    x0, a0, _, k0 = pb.sc.initial()
    att = (a0[A_ALPHA], a0[A_BANK], k0[K_ATTACHED])
    out = {
        "jit_disabled": not hasattr(dynamics.deriv, "py_func"),
        "rhs_type": type(dynamics.deriv).__name__,
    }
    for name, rtol, pos_atol in (("RK45", RK45_RTOL, 1e-3), ("DOP853", DOP853_RTOL, 1e-5)):
        times = []
        for i in range(REPEATS):
            t0 = time.perf_counter()
            sol = solve_scipy(pb, x0, *att, name, rtol, _atol(pos_atol))
            times.append(time.perf_counter() - t0)
            if times[0] >= REPEAT_BELOW_S:
                break
        outcome, t_end, x_end = _scipy_end(sol)
        out[name] = dict(
            t=min(times),
            times=times,
            steps=len(sol.t) - 1,
            nfev=int(sol.nfev),
            outcome=OUTCOME_NAMES[outcome] if outcome >= 0 else sol.message,
            t_end=float(t_end),
            x=[float(v) for v in x_end],
        )
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
