"""The results locks hold on any x86-64 host, whatever its SIMD features
(docs/any-host.md).

A machine without AVX-512 cannot run numpy's AVX-512 loops, so the check comes from
the code: no numpy function whose loop numpy or OpenBLAS picks by the CPU is applied
in the modules the locks and the exactness claims cover (the closed loop, the nodes
of a session, re-simulation, and everything they import of ours), outside the
numba-compiled kernels. Then the locks run with every numpy loop above the
baseline disabled, OpenBLAS's oldest x86-64 kernels and numba generating code for
a generic x86-64, in a cache of their own.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("contract", "simnode", "guidance_node", "pilot_node", "pilot_console", "flightlog")
# what a lock or an exactness claim flies: the closed loop, each node of a session,
# and the re-simulation of a log
LOCKED = (
    "reentry.closedloop",
    "simnode.sim.node",
    "guidance_node.node",
    "pilot_node.node",
    "flightlog.resim",
)
# numpy's ufuncs whose loops differ between its AVX-512, AVX2 and baseline builds
# (measured on numpy 2.4.6, docs/any-host.md): samebits has libm's instead
DISPATCHED = {
    "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh", "arcsinh",
    "arccosh", "arctanh", "exp", "expm1", "exp2", "log", "log1p", "log2", "log10",
    "logaddexp", "logaddexp2", "cbrt", "power", "float_power",
}  # fmt: skip
# BLAS and LAPACK, whose kernels OpenBLAS picks by the CPU
BLAS = {"dot", "vdot", "inner", "matmul", "tensordot", "einsum", "linalg"}
# exponents numpy computes exactly (square, sqrt, reciprocal) on arrays and scalars
EXACT_POWERS = {2, 0.5, 1, 0, -1}
COMPILED = {"njit", "jit", "vectorize", "guvectorize", "cfunc"}


def locked_modules() -> list[str]:
    g = grimp.build_graph(*PACKAGES, "reentry")
    mods = set(LOCKED)
    for m in LOCKED:
        mods |= g.find_upstream_modules(m)
    return sorted(mods)


def _module_file(name: str) -> Path:
    p = ROOT.joinpath(*name.split("."))
    return p / "__init__.py" if p.is_dir() else p.with_suffix(".py")


def _name(node) -> str:
    while isinstance(node, ast.Call):
        node = node.func
    return node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", "")


def _compiled(fn) -> bool:
    return any(_name(d) in COMPILED for d in fn.decorator_list)


def _numpy_attr(node, aliases) -> str | None:
    """'arctan2' for np.arctan2, 'linalg' for np.linalg.solve; None if not numpy's."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name) and node.id in aliases and parts:
        return parts[-1]
    return None


def _literal(node):
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        v = _literal(node.operand)
        return -v if isinstance(v, (int, float)) else None
    return node.value if isinstance(node, ast.Constant) else None


def _scalar_power(node) -> bool:
    """10 ** 7, 2 ** 62, 10.0 ** math.floor(x): a literal base to a literal or a math
    result (Python's own integer or scalar arithmetic)."""
    r = node.right
    scalar = isinstance(r, ast.Call) and isinstance(r.func, ast.Attribute)
    scalar = scalar and getattr(r.func.value, "id", "") == "math"
    return isinstance(_literal(node.left), (int, float)) and (_literal(r) is not None or scalar)


def findings(source: str, filename: str) -> list[str]:
    """Where source applies CPU-dispatched math outside numba-compiled functions."""
    tree = ast.parse(source, filename)
    aliases = {"numpy"}
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            aliases |= {a.asname or a.name for a in n.names if a.name == "numpy"}
    out = []

    def visit(node):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _compiled(node):
            return
        if isinstance(node, ast.Attribute):
            a = _numpy_attr(node, aliases)
            if a in DISPATCHED or a in BLAS:
                out.append(f"{filename}:{node.lineno}: np.{a}")
                return
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("numpy"):
            for a in node.names:
                if a.name in DISPATCHED | BLAS or node.module.startswith("numpy.linalg"):
                    out.append(f"{filename}:{node.lineno}: from {node.module} import {a.name}")
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            out.append(f"{filename}:{node.lineno}: @ (BLAS)")
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            if _literal(node.right) not in EXACT_POWERS and not _scalar_power(node):
                out.append(f"{filename}:{node.lineno}: ** {ast.unparse(node.right)}")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            own = isinstance(node.func.value, ast.Name) and node.func.value.id == "samebits"
            if node.func.attr == "dot" and _numpy_attr(node.func, aliases) is None and not own:
                out.append(f"{filename}:{node.lineno}: .dot() (BLAS)")
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return out


def test_the_locked_code_applies_no_cpu_dispatched_math():
    mods = locked_modules()
    assert "guidance_node.steering" in mods and "simnode.physics.frames" in mods, mods
    found = []
    for m in mods:
        f = _module_file(m)
        found += findings(f.read_text(), str(f.relative_to(ROOT)))
    assert not found, (
        "numpy math whose bits depend on the CPU, in code the locks cover "
        "(use math, simnode.physics.samebits or a numba kernel):\n" + "\n".join(found)
    )


@pytest.mark.parametrize(
    "source,hits",
    [
        ("import numpy as np\nx = np.arctan2(a, b)", 1),
        ("import numpy\nx = numpy.linalg.solve(a, b)", 1),
        ("from numpy.linalg import solve", 1),
        ("from numpy import exp, sin", 1),
        ("y = a @ b", 1),
        ("y = a.dot(b)", 1),
        ("y = a ** 3 + b ** 0.25", 2),
        ("y = a ** 2 + b ** 0.5 + c ** -1 + 10 ** 7 + 10 ** math.floor(x)", 0),
        ("y = 10 ** x", 1),
        ("y = samebits.dot(a, b)", 0),
        ("import numpy as np\nx = np.sin(a) + np.hypot(a, b) + np.sqrt(c)", 0),
        ("import numpy as np\nfrom numba import njit\n@njit(cache=True)\ndef f(a):\n"
         "    return np.exp(a) ** 3", 0),
        ("import numpy as np\ndef f(a):\n    return np.exp(a)", 1),
    ],
)  # fmt: skip
def test_the_check_sees_what_it_looks_for(source, hits):
    assert len(findings(source, "x.py")) == hits, findings(source, "x.py")


LOCKS = [
    "tests/unit/test_golden_guidance.py",
    "tests/unit/test_golden_closedloop.py",
    "tests/unit/test_golden_presets.py",
]


def test_the_locks_hold_on_the_baseline_code_paths(tmp_path):
    """numpy's loops above x86-64-v2 off (AVX2 and AVX-512), OpenBLAS's Prescott
    kernels (SSE3, no FMA) and numba compiling for a generic x86-64 into a cache of
    its own: the locks hold as they do on this CPU's own paths."""
    import numpy as np

    disable = " ".join(np._core._multiarray_umath.__cpu_dispatch__)
    env = dict(
        os.environ,
        NPY_DISABLE_CPU_FEATURES=disable,
        OPENBLAS_CORETYPE="Prescott",
        NUMBA_CPU_NAME="generic",
        NUMBA_CACHE_DIR=str(tmp_path / "numba"),
    )
    p = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:randomly"]
        + LOCKS,
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    tail = (p.stdout + p.stderr)[-4000:]
    assert p.returncode == 0, f"NPY_DISABLE_CPU_FEATURES={disable!r}:\n{tail}"
    assert " passed" in tail and "failed" not in tail, tail
    assert any((tmp_path / "numba").rglob("*.nbi")), "numba compiled into the cache asked for"
