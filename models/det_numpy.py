"""numpy's transcendental functions with bits that do not depend on the CPU,
for the numpy code whose results feed a decision.

numpy picks the SIMD kernels of its own ``exp``, ``expm1``, ``log``,
``power``, ``arctan2``, ``tan``, ``arcsin``... by the CPU it runs on: on this
project's AVX-512 host, with AVX-512 turned off (``NPY_DISABLE_CPU_FEATURES=
"X86_V4 AVX512_ICL AVX512_SPR"``, as on a Haswell) 4.6 % of a million ``exp``
values, 7.4 % of ``arctan2``, 5.3 % of ``power`` and 0.5 % of ``tan`` changed
in the last bit (docs/measurements.md has the whole table). These take
what numpy's take (any shape, broadcasting, scalars: a float back for
scalars) and loop in numba over :mod:`models._det_math`'s plain arithmetic,
within 1-3 ulp of the exact value:

- :func:`exp`, :func:`log`, :func:`arctan2`, :func:`tan` (|x| < pi/2 within
  3 ulp);
- :func:`power` ``x ** a`` for x >= 0: exactly x, x * x and sqrt(x) for a = 1,
  2 and 1/2 (as numpy's own fast paths), else exp(a log x) (within about
  |a log x| + 2 ulp: the ACO's pheromone and heuristic weights).

The elementwise operations numpy does exactly (+, -, *, /, sqrt, hypot,
floor, comparisons) and its sums (a fixed pairwise order) need none of this.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from models import _det_math as _D
from models._kernel_args import broadcast_array

#: :func:`models._det_math.source_digest` when these kernels were last compiled against it (numba's cache
#: notices a change only in this file: a change there must change this line; tests/test_det_math.py)
DET_MATH_DIGEST = "54d12ef36149"

__all__ = ["exp", "log", "arctan2", "tan", "power"]


@njit(cache=True, error_model="numpy")
def _unary(code, x, out):
    """out[i] = f(x[i]) over 1-D arrays, f by ``code`` (0 exp, 1 log, 2 tan): one kernel, one compilation."""
    for i in range(x.shape[0]):
        if code == 0:
            out[i] = _D.exp(x[i])
        elif code == 1:
            out[i] = _D.log(x[i])
        else:
            out[i] = _D.tan(x[i])
    return out


@njit(cache=True, error_model="numpy")
def _binary(code, a, b, out):
    """out[i] = f(a[i], b[i]) over 1-D arrays, f by ``code`` (0 atan2(a, b), 1 a ** b)."""
    for i in range(a.shape[0]):
        if code == 0:
            out[i] = _D.atan2(a[i], b[i])
        else:
            out[i] = _power(a[i], b[i])
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _power(x, a):
    if a == 1.0:
        return x
    if a == 2.0:
        return x * x
    if a == 0.5:
        return math.sqrt(x)
    if a == 0.0:
        return 1.0
    if x < 0.0:
        return math.nan
    return _D.exp(a * _D.log(x))


def _apply(kernel, code: int, *args):
    """The kernel over the arguments broadcast together (new writable contiguous arrays: one
    specialisation); a float for scalar arguments, else an array of the broadcast shape."""
    shape = np.broadcast_shapes(*(np.shape(a) for a in args))
    flat = [broadcast_array(a, shape).reshape(-1) for a in args]
    out = kernel(code, *flat, np.empty(flat[0].shape[0]))
    return float(out[0]) if not shape else out.reshape(shape)


def exp(x):
    """e**x elementwise (:func:`models._det_math.exp`)."""
    return _apply(_unary, 0, x)


def log(x):
    """The natural logarithm elementwise (:func:`models._det_math.log`)."""
    return _apply(_unary, 1, x)


def tan(x):
    """tan(x) (x in rad) elementwise (:func:`models._det_math.tan`: within 3 ulp for |x| < pi/2)."""
    return _apply(_unary, 2, x)


def arctan2(y, x):
    """The angle (rad, in [-pi, pi]) of the vectors (x, y) elementwise (:func:`models._det_math.atan2`)."""
    return _apply(_binary, 0, y, x)


def power(x, a):
    """``x ** a`` elementwise for x >= 0 (NaN for x < 0): x, x * x, sqrt(x)
    exactly for a = 1, 2, 1/2; 1 for a = 0; else exp(a log x) (0 ** a = 0 and
    inf ** a = inf for a > 0)."""
    return _apply(_binary, 1, x, a)
