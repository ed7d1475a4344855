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
import os
import shutil
import tempfile
from pathlib import Path

from simnode.sources import sources_digest

_HERE = Path(__file__).resolve().parent
_PREFIX = "numba-"
_KERNEL_MODULES = ("aero", "atmosphere", "dynamics", "frames", "heating", "integrate")


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=d):
            pass
        return True
    except OSError:
        return False


def kernel_cache_dir(folder: Path = _HERE, environ=os.environ) -> Path | None:
    """Where this package's kernels cache: `numba-<digest>` under $NUMBA_CACHE_DIR
    if set, else the package's __pycache__, else ~/.cache/reentry (an install the
    user cannot write to); None if none is writable (numba then compiles each run)."""
    name = _PREFIX + sources_digest(folder)
    bases = ([Path(environ["NUMBA_CACHE_DIR"])] if environ.get("NUMBA_CACHE_DIR") else
             [Path(folder) / "__pycache__",
              Path(environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "reentry"])
    for base in bases:
        if _writable(base / name):
            _prune(base, keep=name)
            return base / name
    return None


def _prune(base: Path, keep: str) -> None:
    """Remove the caches of other versions of the sources (best effort: a process
    still running an older version only loses its chance to save)."""
    for d in base.glob(_PREFIX + "*"):
        if d.name != keep and d.is_dir():
            shutil.rmtree(d, ignore_errors=True)


def _import_kernels() -> None:
    from numba.core import config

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


_import_kernels()
