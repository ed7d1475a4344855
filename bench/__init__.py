"""Benchmarks of the reentry simulator: `python -m bench` (or `make bench`).

Every module of this package named ``bench_*.py`` is a benchmark with a
``main()`` that measures, then prints a table (see ``bench.common``);
``bench/__main__.py`` runs them all, one after another.

Machines are noisy and this one is shared: a benchmark reports ratios
against baselines timed in the same run, not bare seconds, and the best of
several repeats. The benchmarks are reports: a missed target is printed as
MISS, it does not fail the run.
"""

import os

# One core: the kernels under test are serial; keep numba and BLAS from
# spreading anything over the other core (it is someone else's). This has to
# happen before numba/numpy are first imported, i.e. here.
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
