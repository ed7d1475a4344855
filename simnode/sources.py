"""Which physics this is, and where its compiled kernels are cached.

A hash of the sources of `simnode/physics`: the recorder writes it into every
flight log (metadata `versions`, key `physics`), `reentry resim` says when a log
was recorded with other physics than its own, and the compiled-kernel cache is
named after it (simnode/physics/__init__.py says why). Kept out of that package
so that asking does not import numba and the kernels: the launchers ask whether
the kernels are compiled before they start the nodes.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

PHYSICS_DIR = Path(__file__).resolve().parent / "physics"
_PREFIX = "numba-"


def sources_digest(folder: Path = PHYSICS_DIR) -> str:
    """A hash of the names and contents of every .py file in folder."""
    h = hashlib.sha256()
    for f in sorted(Path(folder).glob("*.py")):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=d):
            pass
        return True
    except OSError:
        return False


def kernel_cache_dir(folder: Path = PHYSICS_DIR, environ=os.environ) -> Path | None:
    """Where the physics kernels cache: `numba-<digest>` under $NUMBA_CACHE_DIR if
    set, else the package's __pycache__, else ~/.cache/reentry (an install the user
    cannot write to); None if none is writable (numba then compiles each run)."""
    name = _PREFIX + sources_digest(folder)
    bases = (
        [Path(environ["NUMBA_CACHE_DIR"])]
        if environ.get("NUMBA_CACHE_DIR")
        else [
            Path(folder) / "__pycache__",
            Path(environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "reentry",
        ]
    )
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


def kernels_cached(
    kernel: str = "integrate.advance", folder: Path = PHYSICS_DIR, environ=os.environ
) -> bool:
    """Whether `kernel` (module.function) of these sources is in the cache already."""
    d = kernel_cache_dir(folder, environ)
    return d is not None and any(d.glob(f"*/{kernel}-*.nbi"))
