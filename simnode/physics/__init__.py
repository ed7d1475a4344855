"""Entry physics: pure functions of numpy arrays (numba-compiled), no I/O.

Both the sim node and the guidance predictor step these very functions; the
only difference is the batch size and the step.

The compiled-kernel cache. numba's `cache=True` keys a function's cached
machine code on its own file's modification time and size only (numba docs,
"Cache invalidation": changes to functions it calls in other files are not
seen). `integrate.advance` inlines `dynamics._forces`, `aero`, `atmosphere`
and `heating`: an edit (or an upgrade) that touches only dynamics.py would
leave advance running the old physics, silently. So the cache lives in a
directory named for a hash of every source file of this package, and any
change to any of them starts a fresh cache. The directory is set for the
decoration of this package's kernels only (numba fixes a function's cache
path when it is decorated), and the process's setting is restored after.
"""

from __future__ import annotations

import importlib
import sys

from numba.core import config

from simnode.sources import kernel_cache_dir

_KERNEL_MODULES = (
    "samebits",
    "aero",
    "atmosphere",
    "dynamics",
    "frames",
    "heating",
    "laws",
    "integrate",
)


def _import_numpy_lowering() -> None:
    """numba's first compile or cache load in a process imports `numba.np.arraymath`,
    whose module-level BLAS probe imports scipy.linalg, only to learn whether a
    compiled np.dot may call BLAS: 0.3-0.4 s of the start of every process that steps
    the physics, a restarted guidance node's among them. These kernels call no BLAS,
    so the module is imported here with scipy hidden from the probe (numba's np.dot
    then uses its own loop in this process). A process that has scipy.linalg already
    pays nothing for the probe and is left as it is."""
    if "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        return
    had = "scipy" in sys.modules
    saved = sys.modules.get("scipy")
    sys.modules["scipy"] = None  # an import of scipy.* raises ImportError
    try:
        importlib.import_module("numba.np.arraymath")
    finally:
        if had:
            sys.modules["scipy"] = saved
        else:
            del sys.modules["scipy"]


def _import_kernels() -> None:
    cache_dir = kernel_cache_dir()
    before = config.CACHE_DIR
    if cache_dir is not None:
        config.CACHE_DIR = str(cache_dir)
    try:
        # every module with @njit(cache=True): their cache paths are fixed now
        for name in _KERNEL_MODULES:
            importlib.import_module(f"{__name__}.{name}")
    finally:
        config.CACHE_DIR = before


_import_numpy_lowering()
_import_kernels()
