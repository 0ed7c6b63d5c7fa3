"""Elementary functions with no library call, for the element kernel's lane loops.

LLVM vectorises a loop over the lanes of a block only if its body calls no library function;
``math.log``, ``math.exp`` and ``math.erf`` are library calls. These are written out on the
IEEE bits of the argument (an LLVM bitcast, which vectorises) and short series, each within a
stated error of the library's (tests/test_element.py).
"""

from __future__ import annotations

import math

import numba as nb
from llvmlite import ir
from numba import types
from numba.core.extending import intrinsic


@intrinsic
def float_bits(typingctx, x):  # noqa: ANN001, ANN202 (numba's intrinsic protocol)
    """The IEEE bits of a float64 as an int64 (an LLVM bitcast, which vectorises)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def bits_float(typingctx, n):  # noqa: ANN001, ANN202
    """The float64 of the IEEE bits n (int64)."""
    if n != types.int64:
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


LN2_HI = 6.93147180369123816490e-01
"""ln 2 to 32 bits (Cody-Waite split: k LN2_HI is exact for |k| < 2^20)."""
LN2_LO = 1.90821492927058770002e-10
"""ln 2 - LN2_HI."""
MANTISSA_MASK = (1 << 52) - 1
EXPONENT_ONE = 1023 << 52


@nb.njit(cache=True, inline="always")
def vector_log(y: float) -> float:
    """ln y for a normal y > 0, with no library call, so that a lane loop calling it vectorises:
    y = 2^e m with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh(s), s = (m - 1) / (m + 1), by its
    series to s^23 (|s| <= 0.172: truncation below 1e-17). Within 2 ulp of ``math.log``."""
    bits = float_bits(y)
    m = bits_float((bits & MANTISSA_MASK) | EXPONENT_ONE)
    e = float((bits >> 52) - 1023)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    e = e + 1.0 if big else e
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    series = 1.0 / 21.0 + z * (1.0 / 23.0)
    series = 1.0 / 19.0 + z * series
    series = 1.0 / 17.0 + z * series
    series = 1.0 / 15.0 + z * series
    series = 1.0 / 13.0 + z * series
    series = 1.0 / 11.0 + z * series
    series = 1.0 / 9.0 + z * series
    series = 1.0 / 7.0 + z * series
    series = 1.0 / 5.0 + z * series
    series = 1.0 / 3.0 + z * series
    return e * LN2_HI + (e * LN2_LO + 2.0 * s * (1.0 + z * series))


@nb.njit(cache=True, inline="always")
def vector_exp(x: float) -> float:
    """e^x for |x| <= 700 (clamped there), with no library call: x = k ln 2 + r with |r| <=
    ln 2 / 2, e^r by its Taylor series to r^13 (truncation below 2e-16), times 2^k built from
    its bits. Within 2 ulp of ``math.exp``."""
    x = min(max(x, -700.0), 700.0)
    k = math.floor(x * 1.4426950408889634 + 0.5)
    kf = float(k)
    r = (x - kf * LN2_HI) - kf * LN2_LO
    p = 1.0 / 479001600.0 + r * (1.0 / 6227020800.0)
    p = 1.0 / 39916800.0 + r * p
    p = 1.0 / 3628800.0 + r * p
    p = 1.0 / 362880.0 + r * p
    p = 1.0 / 40320.0 + r * p
    p = 1.0 / 5040.0 + r * p
    p = 1.0 / 720.0 + r * p
    p = 1.0 / 120.0 + r * p
    p = 1.0 / 24.0 + r * p
    p = 1.0 / 6.0 + r * p
    p = 0.5 + r * p
    p = 1.0 + r * (1.0 + r * p)
    return p * bits_float((k + 1023) << 52)


ERF_P = 0.3275911
ERF_A = (0.254829592, -0.284496736, 1.421413741, -1.453152027, 1.061405429)
"""Abramowitz and Stegun 7.1.26: erf x = 1 - t (a1 + t (a2 + ... + t a5)) exp(-x^2),
t = 1 / (1 + p x), for x >= 0 with an error below 1.5e-7."""


@nb.njit(cache=True, inline="always")
def erf_and_gauss(x: float) -> tuple[float, float]:
    """(erf x, exp(-x^2)) for x >= 0 with no library call (the lane loop vectorises); erf to
    1.5e-7 (Abramowitz and Stegun 7.1.26) and exactly 0 at x = 0, exp(-x^2) to 2 ulp
    (:func:`vector_exp`)."""
    gauss = vector_exp(-x * x)
    t = 1.0 / (1.0 + ERF_P * x)
    a1, a2, a3, a4, a5 = ERF_A
    poly = t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    return (1.0 - poly * gauss if x > 0.0 else 0.0), gauss
