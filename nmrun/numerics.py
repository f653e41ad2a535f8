"""Numerical building blocks of the compiled pathway steps (no physiology here).

:func:`exp_vec` is ``exp`` written in arithmetic the compiler can vectorise. ``math.exp``
compiles to a call into the C library, one unit at a time: a unit loop that calls it
cannot run in SIMD lanes, so the metabolic step (three exponentials per unit) ran
scalar. ``exp_vec`` is the textbook method (Cody & Waite range reduction, a polynomial,
the power of two built from its exponent bits), branch-free, within 1 ulp of
``math.exp`` over the clamped range (tests/test_numerics.py).
"""

from __future__ import annotations

import numpy as np

from nmrun._jit import jit_inline

LOG2E = 1.4426950408889634
# ln 2 split in two (Cody & Waite): n * LN2_HI is exact for |n| < 2**11
LN2_HI = 0.6931471803691238
LN2_LO = 1.9082149292705877e-10
# 1.5 * 2**52: adding it rounds a double to an integer held in the low mantissa bits
ROUNDING_SHIFTER = 6755399441055744.0
# exp_vec clamps its argument here: exp(+-700) is 1e+-304, inside the normal doubles
EXP_ARG_MAX = 700.0
EXPONENT_BIAS = 1023
MANTISSA_BITS = 52
# Taylor coefficients 1/k!, k = 2..13: on |r| <= ln2/2 the remainder is below 4e-18
_C2, _C3, _C4, _C5 = 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0
_C6, _C7, _C8, _C9 = 1.0 / 720.0, 1.0 / 5040.0, 1.0 / 40320.0, 1.0 / 362880.0
_C10, _C11 = 1.0 / 3628800.0, 1.0 / 39916800.0
_C12, _C13 = 1.0 / 479001600.0, 1.0 / 6227020800.0


@jit_inline
def exp_vec(x: float) -> float:
    """exp(x) for x clamped to [-700, 700], vectorisable (within 1 ulp of math.exp).

    x = n ln2 + r with n = round(x / ln2) and |r| <= ln2 / 2; exp(r) by its Taylor
    polynomial (Horner); 2**n from the bits ((n + 1023) << 52).
    """
    x = min(max(x, -EXP_ARG_MAX), EXP_ARG_MAX)
    shifted = x * LOG2E + ROUNDING_SHIFTER
    n = shifted - ROUNDING_SHIFTER
    r = x - n * LN2_HI - n * LN2_LO
    p = _C12 + r * _C13
    p = _C11 + r * p
    p = _C10 + r * p
    p = _C9 + r * p
    p = _C8 + r * p
    p = _C7 + r * p
    p = _C6 + r * p
    p = _C5 + r * p
    p = _C4 + r * p
    p = _C3 + r * p
    p = _C2 + r * p
    p = 1.0 + r * p
    p = 1.0 + r * p
    n_int = np.float64(shifted).view(np.int64) - np.float64(ROUNDING_SHIFTER).view(np.int64)
    scale = np.int64((n_int + EXPONENT_BIAS) << MANTISSA_BITS).view(np.float64)
    return p * scale
