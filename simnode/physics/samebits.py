"""Elementwise math with the same bits on any x86-64 CPU, for the Python side of
the sim and of guidance (docs/any-host.md measures why).

numpy picks its loops for tan, arcsin, arctan2, exp, log, power and most other
transcendental ufuncs at run time by the CPU's SIMD features: its AVX-512 loops
differ from its AVX2 and baseline ones in the last bit, and tanh's AVX2 loop from
its baseline one. BLAS (`@`, `np.dot`, `np.linalg`) picks its kernels by the CPU
too, and they differ from each other. These ufuncs are numba-compiled loops over
the C library's scalar routines, the very ones `math` and the kernels call; `dot`
and `norm3` are plain multiplications and additions in a fixed order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import vectorize

_F2 = ["float64(float64, float64)"]
_F1 = ["float64(float64)"]


@vectorize(_F2, cache=True)
def atan2(y, x):
    """np.arctan2 through libm."""
    return math.atan2(y, x)


@vectorize(_F1, cache=True)
def asin(x):
    """np.arcsin through libm."""
    return math.asin(x)


@vectorize(_F1, cache=True)
def exp(x):
    """np.exp through libm."""
    return math.exp(x)


@vectorize(_F1, cache=True)
def log(x):
    """np.log through libm."""
    return math.log(x)


def dot(a, b):
    """a · b over the last axis, summed from the first component to the last."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    out = a[..., 0] * b[..., 0]
    for i in range(1, a.shape[-1]):
        out = out + a[..., i] * b[..., i]
    return out


def norm3(a) -> float:
    """|a| of one 3-vector."""
    x, y, z = (float(c) for c in a)
    return math.sqrt(x * x + y * y + z * z)


class Singular(ArithmeticError):
    """A 2×2 system with an exactly zero pivot (where LAPACK raises LinAlgError)."""


def solve2(m, b) -> np.ndarray:
    """x with m x = b for a 2×2 m: Gaussian elimination with partial pivoting, as
    LAPACK's dgesv, in one order of operations."""
    (a11, a12), (a21, a22) = ((float(m[0][0]), float(m[0][1])), (float(m[1][0]), float(m[1][1])))
    b1, b2 = float(b[0]), float(b[1])
    if abs(a21) > abs(a11):
        a11, a12, a21, a22, b1, b2 = a21, a22, a11, a12, b2, b1
    if a11 == 0.0:
        raise Singular("zero pivot")
    f = a21 / a11
    u22 = a22 - f * a12
    if u22 == 0.0:
        raise Singular("zero pivot")
    x2 = (b2 - f * b1) / u22
    return np.array([(b1 - a12 * x2) / a11, x2])


def lstsq_rank1(j, r) -> np.ndarray:
    """The least-norm least-squares x of j x ≈ r for a 2×2 j of rank at most one, where
    the pseudo-inverse is jᵀ / ‖j‖²: zero for j = 0."""
    j = np.asarray(j, float)
    s = float(j[0, 0] ** 2 + j[0, 1] ** 2 + j[1, 0] ** 2 + j[1, 1] ** 2)
    if s == 0.0:
        return np.zeros(2)
    r1, r2 = float(r[0]), float(r[1])
    return np.array([(j[0, 0] * r1 + j[1, 0] * r2) / s, (j[0, 1] * r1 + j[1, 1] * r2) / s])
