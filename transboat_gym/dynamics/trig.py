"""Branch-free ``sin`` and ``cos`` for the compiled kernels (:func:`sincos`).

numpy's and libm's ``sin``/``cos`` are scalar calls, and a call in a loop is never vectorised,
so the kernels (:mod:`.kernels`' RK4, :mod:`.composed`'s wave loads) use this one: a Cody-Waite
reduction ``x = k pi/2 + r``, Taylor polynomials on ``|r| <= pi/4`` and the quadrant as exact
0/+-1 weights. Its error and the derivation of the constants: ``docs/design/kernels.md``, "sin
and cos".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import OPTS

__all__ = ["sincos", "sincos_array"]

# x = k pi/2 + r, |r| <= pi/4 (Cody-Waite). pi/2 = _P1 + _P2 to 2^-84: _P1 carries 30
# significant bits, so k * _P1 is exact for |k| < 2^23 (|x| < 1.3e7 rad) and so is x - k * _P1
# (Sterbenz); the rounding of k * _P2 and the split's own error stay below 1e-18 there. Split
# from 110 decimal digits of pi; a test re-derives it.
_P1 = float.fromhex("0x1.921fb54800000p+0")
_P2 = float.fromhex("-0x1.de973dcb3b39ap-31")
_TWO_OVER_PI = float.fromhex("0x1.45f306dc9c883p-1")
# Taylor coefficients: the first omitted terms, r^19/19! and r^18/18! at pi/4, are below 3e-18.
_S3, _S5, _S7, _S9, _S11, _S13, _S15, _S17 = (
    (-1) ** n / math.factorial(2 * n + 1) for n in range(1, 9)
)
_C2, _C4, _C6, _C8, _C10, _C12, _C14, _C16 = (
    (-1) ** n / math.factorial(2 * n) for n in range(1, 9)
)


@njit(**OPTS)
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` without branches or libm calls, so that loops over it vectorise.

    Within 1.2e-16 of numpy's ``sin``/``cos`` for ``|x| <= 1.3e7`` rad, measured up to 1e8 rad
    with FMA (``docs/design/kernels.md``); without FMA the reduction loses ~``|x| * 1e-16``
    beyond 1.3e7 rad. NaN and inf give NaN. Callable from other jitted code.
    """
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - k * _P1) - k * _P2
    z = r * r
    ps = ((((((_S17 * z + _S15) * z + _S13) * z + _S11) * z + _S9) * z + _S7) * z + _S5) * z + _S3
    pc = ((((((_C16 * z + _C14) * z + _C12) * z + _C10) * z + _C8) * z + _C6) * z + _C4) * z + _C2
    sr = r + (r * z) * ps
    cr = 1.0 + z * pc
    # sin/cos of the quadrant m = k mod 4, as exact 0/+-1 floats: sin(m pi/2) = e (2 - m) and
    # cos(m pi/2) = (1 - e)(1 - m) with e = m mod 2. Products with them are exact, so is the sum.
    m = k - 4.0 * np.floor(0.25 * k)
    e = m - 2.0 * np.floor(0.5 * m)
    sk = e * (2.0 - m)
    ck = (1.0 - e) * (1.0 - m)
    return sr * ck + cr * sk, cr * ck - sr * sk


@njit(**OPTS)
def _sincos_loop(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


def sincos_array(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sincos` over an array (for tests and inspection), returns ``(sin, cos)``."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    flat = x.reshape(-1)
    s, c = np.empty_like(flat), np.empty_like(flat)
    _sincos_loop(flat, s, c)
    return s.reshape(x.shape), c.reshape(x.shape)
