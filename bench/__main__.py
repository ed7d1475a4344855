"""Run every benchmark of the package: the modules bench/bench_*.py, in name order.

    python -m bench              all of them
    python -m bench physics      only those whose name contains "physics"
    python -m bench --list       their names

Each module's ``main()`` is called in turn, in this one process. A benchmark
that raises is reported and the others still run; the exit code is 1 only
then (a missed target is a result, not an error).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import time
import traceback

import bench


def discover() -> list[str]:
    """Names of the benchmark modules (bench_*), sorted."""
    return sorted(
        m.name
        for m in pkgutil.iter_modules(bench.__path__)
        if m.name.startswith("bench_") and not m.ispkg
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    ap.add_argument("only", nargs="*", help="run only modules whose name contains one of these")
    ap.add_argument("--list", action="store_true", help="list the benchmark modules and exit")
    args = ap.parse_args(argv)
    names = discover()
    if args.only:
        names = [n for n in names if any(s in n for s in args.only)]
    if args.list:
        print("\n".join(names))
        return 0
    if not names:
        print("no benchmark modules matched", file=sys.stderr)
        return 1
    failed = []
    t_all = time.perf_counter()
    for name in names:
        print(f"=== {name} ===", flush=True)
        t0 = time.perf_counter()
        try:
            importlib.import_module(f"bench.{name}").main()
        except Exception:
            traceback.print_exc()
            failed.append(name)
        print(f"--- {name}: {time.perf_counter() - t0:.1f} s\n", flush=True)
    print(
        f"{len(names)} benchmark module(s) in {time.perf_counter() - t_all:.1f} s"
        + (f"; FAILED (raised): {', '.join(failed)}" if failed else "")
    )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
