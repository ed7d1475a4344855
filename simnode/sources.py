"""Which physics this is: a hash of the sources of `simnode/physics`.

Kept out of that package so that asking does not import numba and the kernels: the
recorder writes it into every flight log (metadata `versions`, key `physics`), and
`reentry resim` says when a log was recorded with other physics than its own.
simnode/physics/__init__.py names its compiled-kernel cache after it.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

PHYSICS_DIR = Path(__file__).resolve().parent / "physics"


def sources_digest(folder: Path = PHYSICS_DIR) -> str:
    """A hash of the names and contents of every .py file in folder."""
    h = hashlib.sha256()
    for f in sorted(Path(folder).glob("*.py")):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]
