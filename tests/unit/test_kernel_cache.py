"""The compiled-kernel cache follows every physics source file, not only the
cached function's own (simnode/physics/__init__.py says why).

The real case is tested on a copy of the package in a temporary directory:
compile `dynamics._deriv` (cached), change only heating.py (which _deriv
inlines), run again in a new process. With numba's own per-file check the
second process would load the stale machine code and print the old heat rate.
"""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import simnode.physics as physics
from simnode.sources import kernel_cache_dir, kernels_cached, sources_digest

PROBE = """
import numpy as np
from simnode.physics import dynamics, layout as L
p = np.zeros(L.NP)
p[L.P_MU], p[L.P_RADIUS], p[L.P_GRAV_MODE] = 3.986e14, 6.371e6, L.GRAV_INVERSE_SQUARE
p[L.P_ATM_MODE], p[L.P_RHO0], p[L.P_INV_H], p[L.P_DENS_FACTOR] = L.ATM_EXPONENTIAL, 1.2, 1 / 7200, 1.0
p[L.P_MASS], p[L.P_AREA], p[L.P_NOSE_R], p[L.P_K_SG] = 1000.0, 10.0, 1.0, 1.7415e-4
p[L.P_HS_MCP] = 1.0
x = np.array([6.371e6 + 60e3, 0, 0, 0, 7000.0, 0, 0, 300.0])
dx = np.empty(8)
dynamics._deriv(x, 0.3, 1.0, 1.0, 0.0, 0.0, p, np.zeros(2), dx)
st = dynamics._deriv.stats
print(repr(float(dx[L.X_Q])), sum(st.cache_hits.values()), sum(st.cache_misses.values()))
"""


def _copy_package(tmp_path) -> Path:
    root = tmp_path / "pkg"
    dst = root / "simnode" / "physics"
    shutil.copytree(
        Path(physics.__file__).parent, dst, ignore=shutil.ignore_patterns("__pycache__")
    )
    (root / "simnode" / "__init__.py").write_text("")
    shutil.copy(Path(physics.__file__).parent.parent / "sources.py", root / "simnode")
    return root


def _probe(root, env_extra=None):
    import os

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(root), **(env_extra or {}))
    out = subprocess.run(
        [sys.executable, "-c", PROBE],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    q, hits, misses = out.stdout.split()
    return float(q), int(hits), int(misses)


def test_a_change_to_an_inlined_module_recompiles_its_callers(tmp_path):
    root = _copy_package(tmp_path)
    folder = root / "simnode" / "physics"
    assert not kernels_cached("dynamics._deriv", folder, environ={})
    q1, _, misses = _probe(root)
    assert misses == 1  # compiled (and saved)
    assert kernels_cached("dynamics._deriv", folder, environ={})  # what the launchers ask
    assert not kernels_cached("integrate.advance", folder, environ={})
    q1_again, hits, misses = _probe(root)
    assert (q1_again, hits, misses) == (q1, 1, 0)  # loaded from the cache
    heating = root / "simnode" / "physics" / "heating.py"
    src = heating.read_text()
    old = "return p[P_K_SG] * math.sqrt(rho / p[P_NOSE_R]) * v * v * v"
    assert src.count(old) == 1
    heating.write_text(src.replace(old, "return 2.0 * " + old[len("return ") :]))
    q2, hits, misses = _probe(root)
    assert (hits, misses) == (0, 1)
    # exactly twice: the new heating.py was compiled into _deriv, not the cached old one
    assert q2 == 2.0 * q1
    # one cache directory: the old version's was pruned
    assert [d.name for d in (heating.parent / "__pycache__").glob("numba-*")] == [
        f"numba-{sources_digest(heating.parent)}"
    ]


def test_the_cache_dir_is_named_for_the_sources_and_honours_numba_cache_dir(tmp_path):
    root = _copy_package(tmp_path)
    folder = root / "simnode" / "physics"
    d1 = sources_digest(folder)
    (folder / "layout.py").write_text((folder / "layout.py").read_text() + "\n# touched\n")
    d2 = sources_digest(folder)
    assert d1 != d2 and len(d2) == 16
    assert kernel_cache_dir(folder, environ={}) == folder / "__pycache__" / f"numba-{d2}"
    user = tmp_path / "user-cache"
    assert kernel_cache_dir(folder, environ={"NUMBA_CACHE_DIR": str(user)}) == user / f"numba-{d2}"
    # the process's own setting is left as it was after the kernels were decorated
    import os

    from numba.core import config

    assert config.CACHE_DIR == os.environ.get("NUMBA_CACHE_DIR", "")


def test_every_module_with_cached_kernels_is_decorated_under_the_hashed_dir():
    folder = Path(physics.__file__).parent
    with_njit = sorted(
        f.stem
        for f in folder.glob("*.py")
        if f.stem != "__init__" and re.search(r"^@\w+\(.*cache=True", f.read_text(), re.M)
    )
    assert with_njit == sorted(physics._KERNEL_MODULES)
