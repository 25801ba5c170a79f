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

- :func:`exp` (:func:`exp_neg` for x <= 0: faster), :func:`log`,
  :func:`arctan2`, :func:`tan` (|x| < pi/2 within 3 ulp);
- :func:`power` ``x ** a`` for x >= 0 and one exponent: exactly x, x * x and sqrt(x) for a = 1,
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
DET_MATH_DIGEST = "0fc723bf1d7a"

__all__ = ["exp", "exp_neg", "log", "arctan2", "tan", "power"]


@njit(cache=True, error_model="numpy")
def _exp_k(x, nonpositive, out):
    """out[i] = exp(x[i]); ``nonpositive``: every x[i] <= 0, by :func:`models._det_math.exp_neg` (no branch,
    no call: the loop vectorises)."""
    if nonpositive:
        for i in range(x.shape[0]):
            out[i] = _D.exp_neg(x[i])
    else:
        for i in range(x.shape[0]):
            out[i] = _D.exp(x[i])
    return out


@njit(cache=True, error_model="numpy")
def _other_k(code, a, b, power_of, out):
    """out[i] = log(a[i]) (code 0), tan(a[i]) (1), atan2(a[i], b[i]) (2) or a[i] ** power_of (3, see
    :func:`power`): one kernel for the functions used on a few values at a time."""
    for i in range(a.shape[0]):
        v = a[i]
        if code == 0:
            out[i] = _D.log(v)
        elif code == 1:
            out[i] = _D.tan(v)
        elif code == 2:
            out[i] = _D.atan2(v, b[i])
        elif power_of == 1.0:
            out[i] = v
        elif power_of == 2.0:
            out[i] = v * v
        elif power_of == 0.5:
            out[i] = math.sqrt(v)
        elif power_of == 0.0:
            out[i] = 1.0
        elif v < 0.0:
            out[i] = math.nan
        else:
            out[i] = _D.exp(power_of * _D.log(v))
    return out


def _flat(value) -> np.ndarray:
    """``value`` as a writable C-contiguous 1-D float64 array (itself when it already is one: one kernel
    specialisation, no copy)."""
    a = np.asarray(value, dtype=float)
    if a.ndim != 1 or not (a.flags.c_contiguous and a.flags.writeable):
        a = broadcast_array(a, a.shape).reshape(-1)
    return a


def _apply(kernel, arrays, before=(), after=()):
    """``kernel(*before, *arrays, *after, out)`` over the arrays broadcast together; a float for scalar
    arguments, else an array of the broadcast shape."""
    shape = np.broadcast_shapes(*(np.shape(a) for a in arrays))
    flat = [_flat(a if np.shape(a) == shape else np.broadcast_to(a, shape)) for a in arrays]
    out = kernel(*before, *flat, *after, np.empty(flat[0].shape[0]))
    return float(out[0]) if not shape else out.reshape(shape)


def exp(x):
    """e**x elementwise (:func:`models._det_math.exp`)."""
    return _apply(_exp_k, [x], after=(False,))


def exp_neg(x):
    """e**x elementwise for x <= 0 (:func:`models._det_math.exp_neg`: below -708, exp(-708)), the
    same bits as :func:`exp` there and several times faster (the loop vectorises)."""
    return _apply(_exp_k, [x], after=(True,))


def log(x):
    """The natural logarithm elementwise (:func:`models._det_math.log`)."""
    return _apply(_other_k, [x, x], before=(0,), after=(0.0,))


def tan(x):
    """tan(x) (x in rad) elementwise (:func:`models._det_math.tan`: within 3 ulp for |x| < pi/2)."""
    return _apply(_other_k, [x, x], before=(1,), after=(0.0,))


def arctan2(y, x):
    """The angle (rad, in [-pi, pi]) of the vectors (x, y) elementwise (:func:`models._det_math.atan2`)."""
    return _apply(_other_k, [y, x], before=(2,), after=(0.0,))


def power(x, a: float):
    """``x ** a`` elementwise for x >= 0 (NaN for x < 0) and one exponent ``a``: x, x * x, sqrt(x)
    exactly for a = 1, 2, 1/2; 1 for a = 0; else exp(a log x) (0 ** a = 0 and inf ** a = inf for a > 0)."""
    return _apply(_other_k, [x, x], before=(3,), after=(float(a),))


def warm_up() -> None:
    """Compile (or load from the cache) every kernel, e.g. in a first run's compile worker."""
    one = np.ones(1)
    exp(one), exp_neg(-one), log(one), tan(one), arctan2(one, one), power(one, 1.5)
