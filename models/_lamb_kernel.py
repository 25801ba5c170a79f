"""Compiled (numba) kernel of the Lamb-Oseen field with its time and depth
interpolation: one fused loop over points and vortices, no temporaries.

It computes exactly what :func:`models.ocean.lamb_oseen_velocity` does with
the parameters of :meth:`models.ocean.LambVortexField.parameters` (the numpy
reference implementation the tests compare it with), 5-10 times faster.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from models._det_math import exp_neg, expm1_neg

#: :func:`models._det_math.source_digest` when these kernels were last compiled against it (numba's cache
#: notices a change only in this file: a change there must change this line; tests/test_det_math.py)
DET_MATH_DIGEST = "0fc723bf1d7a"

__all__ = ["lamb_field", "lamb_steady"]

_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")  # (inlined: a cold cache would compile it once per literal ``comp``)
def _interp(table, i, f, v, comp):
    return table[i, v, comp] * (1.0 - f) + table[i + 1, v, comp] * f


@njit(cache=True)
def lamb_field(x, y, z, t, time_table, period, layer_table, z0, dz, gamma, out):
    """Velocity of Lamb-Oseen vortices at points (x, y, z) (m) and times t (s).

    time_table : (K, n, 4) rows (cx, cy, strength, radius) of the random-walk
        steps, one every ``period`` s (K = 1: steady).
    layer_table : (L, n, 4) per-layer (dx, dy, radius factor, strength factor)
        at depths z0 + j dz (L = 1: one layer).
    out : (P, 3) written with (u, v, w) in m/s.
    """
    P = x.shape[0]
    K = time_table.shape[0]
    n = time_table.shape[1]
    L = layer_table.shape[0]
    for p in range(P):
        if K > 1:
            s = max(t[p], 0.0) / period
            if s > K - 1.0:
                s = K - 1.0
            k = min(int(s), K - 2)
            fk = s - k
        else:
            k = 0
            fk = 0.0
        if L > 1:
            sz = (z[p] - z0) / dz
            if sz < 0.0:
                sz = 0.0
            if sz > L - 1.0:
                sz = L - 1.0
            j = min(int(sz), L - 2)
            fj = sz - j
        else:
            j = 0
            fj = 0.0
        u = 0.0
        v = 0.0
        w = 0.0
        for i in range(n):
            if K > 1:
                cx = _interp(time_table, k, fk, i, 0)
                cy = _interp(time_table, k, fk, i, 1)
                g = _interp(time_table, k, fk, i, 2)
                r = _interp(time_table, k, fk, i, 3)
            else:
                cx = time_table[0, i, 0]
                cy = time_table[0, i, 1]
                g = time_table[0, i, 2]
                r = time_table[0, i, 3]
            if L > 1:
                cx += _interp(layer_table, j, fj, i, 0)
                cy += _interp(layer_table, j, fj, i, 1)
                r *= _interp(layer_table, j, fj, i, 2)
                g *= _interp(layer_table, j, fj, i, 3)
            dx = x[p] - cx
            dy = y[p] - cy
            r2 = dx * dx + dy * dy
            q = r2 / (r * r)
            kk = (g / _TWO_PI) * (-expm1_neg(-q)) / max(r2, 1e-300)
            u -= kk * dy
            v += kk * dx
            if gamma != 0.0:
                w += (gamma / _TWO_PI) * g / r * exp_neg(-0.5 * q)
        out[p, 0] = u
        out[p, 1] = v
        out[p, 2] = w
    return out


@njit(cache=True, error_model="numpy")
def lamb_steady(x, y, cx, cy, strength, radius, gamma, u, v, w):
    """Velocity (m/s, added into ``u, v, w`` (P,)) of steady Lamb-Oseen vortices
    without depth layers at points ``x, y`` (P,) m: centres ``cx, cy`` (n,) m,
    strengths (n,) m^2/s, core radii (n,) m. The same operations in the same
    order as :func:`lamb_field` (and :func:`models.ocean.lamb_oseen_velocity`
    with these functions), the vortices outside, the points inside: a loop
    the compiler vectorises, as fast as numpy's own SIMD exp."""
    P = x.shape[0]
    for i in range(cx.shape[0]):
        a = strength[i] / _TWO_PI
        l2 = radius[i] * radius[i]
        for p in range(P):
            dx = x[p] - cx[i]
            dy = y[p] - cy[i]
            r2 = dx * dx + dy * dy
            k = a * (-expm1_neg(-(r2 / l2))) / max(r2, 1e-300)
            u[p] -= k * dy
            v[p] += k * dx
        if gamma != 0.0:
            c = (gamma / _TWO_PI) * strength[i] / radius[i]
            for p in range(P):
                dx = x[p] - cx[i]
                dy = y[p] - cy[i]
                w[p] += c * exp_neg(-0.5 * ((dx * dx + dy * dy) / l2))
    return u, v, w


def warm_up() -> None:
    """Compile (or load from the cache) once, e.g. before timing."""
    one = np.zeros(1)
    lamb_field(one, one, one, one, np.ones((1, 1, 4)), 1.0, np.ones((1, 1, 4)), 0.0, 1.0, 0.0, np.zeros((1, 3)))
    lamb_steady(one, one, one, one, one, one, 0.0, np.zeros(1), np.zeros(1), np.zeros(1))
