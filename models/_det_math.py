"""The transcendental functions of the compiled kernels, written as plain
arithmetic so that their bits do not depend on the CPU.

The C library picks its ``exp``, ``expm1``, ``log``, ``atan2`` and ``tan`` by
the CPU it runs on (glibc's variants with and without FMA round differently:
with ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2_Usable,-FMA_Usable`` on this
project's host, 129 of 200 000 ``exp`` values, 132 ``expm1``, 42 ``atan2``
and 4 ``tan`` changed in the last bit, and the default mission's record with
them). The kernels call these instead: additions, multiplications, divisions
and ``floor`` only, in a fixed order (numba compiles without fast-math, so no
contraction into FMA and no reassociation), each within 3 ulp of the exact
value on the ranges the kernels use (tests/test_det_math.py measures it).

- :func:`exp_neg` (x <= 0): Cody-Waite reduction by ln 2, degree-13 Taylor;
  :func:`exp` the same for any x (the scale by 2**n split where it would
  overflow or underflow);
- :func:`log` (x > 0): fdlibm's reduction to sqrt(1/2) <= m < sqrt(2) and its
  polynomial in s = (m - 1) / (m + 1) (within 1 ulp);
- :func:`expm1_neg` (x <= 0): a degree-18 Taylor series above -1/2 (full
  relative precision near 0), ``exp_neg(x) - 1`` below;
- :func:`atan2`: Cephes' rational ``atan`` (S. L. Moshier) on the reduced
  argument, the quadrant from the signs;
- :func:`tan`: reduction by pi (Cody-Waite), the fold at pi/4, Taylor series
  of sine and cosine (3 ulp for |x| < pi/2, what the kernels use).
"""
from __future__ import annotations

import math

import numpy as np
from llvmlite import ir as lir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["exp_neg", "exp", "expm1_neg", "log", "atan2", "tan", "source_digest", "DEPENDENTS"]

#: the kernel modules that compile these functions into theirs: numba's cache notices a change only in
#: the file of the function it compiled, so each of them states :func:`source_digest` as ``DET_MATH_DIGEST``
#: (tests/test_det_math.py holds them equal) and a change here changes them, and their cached code
DEPENDENTS = ("models._compiled_physics", "models._lamb_kernel", "planners.path._compiled_firefly",
              "models.det_numpy")

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split so that n * _LN2_HI is exact (Cody-Waite)
_LN2_LO = 1.90821492927058770002e-10
_PI = 3.141592653589793
_PIO2 = 1.5707963267948966
_PIO4 = 0.7853981633974483
_PI_HI = 3.1415926534682512  # pi split so that k * _PI_HI is exact for |k| < 2**20
_PI_LO = 1.2154201013012384e-10
_PIO2_HI = 1.5707963267341256  # pi / 2 split likewise
_PIO2_LO = 6.077100506506192e-11
_T3P8 = 2.414213562373095  # tan(3 pi / 8)
_MOREBITS = 6.123233995736766e-17  # pi / 2 - _PIO2
_SQRT_HALF = 0.7071067811865476
_LG = (6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01, 2.222219843214978396e-01,
       1.818357216161805012e-01, 1.531383769920937332e-01, 1.479819860511658591e-01)  # fdlibm's e_log.c Lg1..7


def source_digest() -> str:
    """The first 12 hex digits of the SHA-256 of this file's text."""
    import hashlib
    from pathlib import Path

    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:12]


@intrinsic
def _int_bits_as_float(typingctx, x):
    """The float64 whose bits are the int64 x (to build 2**n without a call)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], lir.DoubleType())

    return sig, codegen


@njit(cache=True, error_model="numpy", inline="always")
def _exp_reduced(x):
    """(p, nf): x = nf ln 2 + r with |r| <= ln 2 / 2 (Cody-Waite, nf a whole
    float) and p the degree-13 Taylor polynomial of exp(r), so exp(x) = p 2**nf."""
    nf = math.floor(x * _LOG2E + 0.5)
    r = (x - nf * _LN2_HI) - nf * _LN2_LO
    p = 1.0 + r * (1.0 + r * (0.5 + r * (0.16666666666666666 + r * (0.041666666666666664 + r * (0.008333333333333333 + r * (0.001388888888888889 + r * (0.0001984126984126984 + r * (2.48015873015873e-05 + r * (2.7557319223985893e-06 + r * (2.755731922398589e-07 + r * (2.505210838544172e-08 + r * (2.08767569878681e-09 + r * (1.6059043836821613e-10)))))))))))))  # noqa: E501
    return p, nf


@njit(cache=True, error_model="numpy", inline="always")
def exp_neg(x):
    """exp(x) for x <= 0 within 1 ulp (below -708: exp(-708)), without a
    branch or a call, so that loops over points vectorise: x = n ln 2 + r,
    |r| <= ln 2 / 2, a degree-13 Taylor polynomial of exp(r) times 2**n."""
    x = x if x > -708.0 else -708.0  # (NaN too: its result is not used)
    p, nf = _exp_reduced(x)
    return p * _int_bits_as_float((np.int64(nf) + 1023) << 52)


@njit(cache=True, error_model="numpy", inline="always")
def exp(x):
    """exp(x) for any float x within 1 ulp (0 below -745.2, inf above
    709.79, NaN for NaN): :func:`exp_neg`'s reduction and polynomial, the
    scale 2**n applied in two exact steps where n is near the exponent's ends."""
    if x != x:
        return x
    if x > 709.782712893384:
        return math.inf
    if x < -745.2:
        return 0.0
    p, nf = _exp_reduced(x)
    n = np.int64(nf)
    if n > 1000:
        return p * _int_bits_as_float((n - 512 + 1023) << 52) * 1.3407807929942597e154  # 2**512
    if n < -1000:
        return p * _int_bits_as_float((n + 512 + 1023) << 52) * 7.458340731200207e-155  # 2**-512
    return p * _int_bits_as_float((n + 1023) << 52)


@njit(cache=True, error_model="numpy", inline="always")
def log(x):
    """The natural logarithm within 1 ulp (fdlibm's e_log.c): x = 2**k m with
    sqrt(1/2) <= m < sqrt(2) (``frexp``, exact), f = m - 1 (exact), s = f /
    (2 + f), log(1 + f) = f - (f^2/2 - s (f^2/2 + R(s^2))); -inf at 0, NaN
    below 0 and for NaN, inf at inf."""
    if not x > 0.0:
        return -math.inf if x == 0.0 else math.nan
    if x == math.inf:
        return x
    m, e = math.frexp(x)
    if m < _SQRT_HALF:
        m = m + m
        e -= 1
    f = m - 1.0
    dk = float(e)
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG[1] + w * (_LG[3] + w * _LG[5]))
    t2 = z * (_LG[0] + w * (_LG[2] + w * (_LG[4] + w * _LG[6])))
    hfsq = 0.5 * f * f
    return dk * _LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + dk * _LN2_LO)) - f)


@njit(cache=True, error_model="numpy", inline="always")
def expm1_neg(x):
    """exp(x) - 1 for x <= 0, with full relative precision near 0: above -1/2
    the Taylor series x (1 + x/2 (1 + x/3 (1 + ...))) to degree 18, below
    :func:`exp_neg` less 1 (no cancellation there)."""
    if x < -0.5:
        return exp_neg(x) - 1.0
    s = 1.0
    for k in range(18, 1, -1):
        s = 1.0 + s * x / k
    return x * s


@njit(cache=True, error_model="numpy", inline="always")
def _atan_pos(x):
    """atan(x) for x >= 0 (Cephes' atan: the reduction at tan(3 pi/8) and 0.66, its rational function)."""
    y = 0.0
    more = 0.0
    if x > _T3P8:
        y = _PIO2
        more = _MOREBITS
        x = -1.0 / x
    elif x > 0.66:
        y = _PIO4
        more = 0.5 * _MOREBITS
        x = (x - 1.0) / (x + 1.0)
    z = x * x
    p = (((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z
         - 1.228866684490136173410e2) * z - 6.485021904942025371773e1
    q = ((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z + 4.328810604912902668951e2) * z
         + 4.853903996359136964868e2) * z + 1.945506571482613964425e2
    z = z * p / q
    return y + ((x * z + x) + more)


@njit(cache=True, error_model="numpy", inline="always")
def atan2(y, x):
    """The angle (rad, in [-pi, pi]) of the vector (x, y), as ``math.atan2``
    for finite numbers (signed zeros: +0 for y = +-0 and x >= 0, pi for y = +0 and
    x < 0, -pi for y = -0 and x < 0; NaN in: NaN out)."""
    if x != x or y != y:
        return x + y
    if x == 0.0:
        if y > 0.0:
            return _PIO2
        if y < 0.0:
            return -_PIO2
        return y if math.copysign(1.0, x) > 0.0 else math.copysign(_PI, y)
    if y == 0.0:
        return y if x > 0.0 else math.copysign(_PI, y)
    a = _atan_pos(abs(y) / abs(x))
    if x < 0.0:
        a = _PI - a
    return a if y > 0.0 else -a


@njit(cache=True, error_model="numpy", inline="always")
def _sin_cos_reduced(r):
    """sin(r) and cos(r) for |r| <= pi/4 (Taylor series to degree 19 and 18)."""
    z = r * r
    s = 1.0
    for k in range(19, 2, -2):
        s = 1.0 - s * z / (k * (k - 1))
    c = 1.0
    for k in range(18, 1, -2):
        c = 1.0 - c * z / (k * (k - 1))
    return r * s, c


@njit(cache=True, error_model="numpy", inline="always")
def tan(x):
    """tan(x) (x in rad): reduced by pi to [-pi/2, pi/2] (Cody-Waite), folded at pi/4 (tan(a) =
    1 / tan(pi/2 - a)), from the Taylor series of sine and cosine. Within 3 ulp for |x| < pi/2 (the
    kernels' half turns and pitch limits); beyond, the reduction's rounding (about 1e-16 rad) costs
    relative accuracy near the odd multiples of pi/2, about 1e-16 / |cos x|."""
    k = math.floor(x / _PI + 0.5)
    r = (x - k * _PI_HI) - k * _PI_LO
    a = abs(r)
    if a > _PIO4:
        s, c = _sin_cos_reduced((_PIO2_HI - a) + _PIO2_LO)
        t = c / s
    else:
        s, c = _sin_cos_reduced(a)
        t = s / c
    return t if r >= 0.0 else -t
