"""Products and least squares in a fixed summation order, without BLAS.

numpy's ``@``, ``np.dot``, ``np.linalg.lstsq`` / ``pinv`` and the norm of a
1-D vector call the BLAS / LAPACK that numpy was built with, and those pick
their kernels by the CPU they run on (OpenBLAS: ``OPENBLAS_CORETYPE``): the
same product can differ in its last bits from one machine to the next, and a
planner that compares two such numbers can then choose differently. The
functions here compute the same quantities from element-wise operations in a
stated order (IEEE arithmetic, so the bits are the same on every CPU); they
serve every product whose result feeds a planner's decision (spline samples,
control-point fits, distances).

The shapes are small (a handful of control points), so a loop over the
summed index with whole-array multiply-adds costs little.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["matmul", "dot", "weighted_sum", "norm", "lstsq"]


def matmul(A: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``A @ X`` for A (..., m, n) and X (..., n, k) (broadcast over the
    leading axes), summed over n in ascending order: ``A[..., 0] X[0] +
    A[..., 1] X[1] + ...``."""
    A = np.asarray(A, float)
    X = np.asarray(X, float)
    n = A.shape[-1]
    if X.shape[-2] != n:
        raise ValueError(f"matmul: shapes {A.shape} and {X.shape} do not align")
    out = A[..., :, 0, None] * X[..., None, 0, :]
    for j in range(1, n):
        out = out + A[..., :, j, None] * X[..., None, j, :]
    return out


def dot(a, b) -> np.ndarray:
    """The dot products (...) of a and b (..., k) (broadcast) over their last
    axis, summed in ascending order (numpy's ``@`` / ``np.dot`` of 1-D arrays
    go through BLAS)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    out = a[..., 0] * b[..., 0]
    for j in range(1, a.shape[-1]):
        out = out + a[..., j] * b[..., j]
    return out


def weighted_sum(w, x) -> float:
    """``w @ x`` for two 1-D arrays of any length (ensemble weights and
    member values), correctly rounded: :func:`math.fsum` of the element-wise
    products (the result does not depend on any summation order)."""
    return math.fsum(np.multiply(np.asarray(w, float), np.asarray(x, float)).tolist())


def norm(v) -> float:
    """The Euclidean length of one vector (3,) or (2,), by :func:`math.hypot`
    (numpy's norm of a 1-D array goes through BLAS's dot)."""
    return math.hypot(*(float(x) for x in np.asarray(v, float).ravel()))


def lstsq(A: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The least-squares solution X (n, k) of ``A X = Y`` for A (N, n) of full
    column rank (N >= n) and Y (N, k), by Householder QR in a fixed order
    (column by column, the reflections applied in turn, then back
    substitution). A column that the earlier ones span (its pivot below
    1e-13 of the largest) gets 0."""
    R = np.array(A, float, copy=True)
    Z = np.array(Y, float, copy=True)
    if Z.ndim == 1:
        return lstsq(R, Z[:, None])[:, 0]
    N, n = R.shape
    if N < n:
        raise ValueError(f"lstsq: {N} rows cannot determine {n} unknowns")
    for j in range(n):
        x = R[j:, j]
        s = float(np.sum(x * x))
        if s == 0.0:
            continue
        alpha = -math.copysign(math.sqrt(s), float(x[0]))
        v = x.copy()
        v[0] -= alpha
        vv = float(np.sum(v * v))
        if vv == 0.0:
            continue
        f = 2.0 / vv
        R[j:, j:] -= f * v[:, None] * np.sum(v[:, None] * R[j:, j:], axis=0)[None, :]
        Z[j:] -= f * v[:, None] * np.sum(v[:, None] * Z[j:], axis=0)[None, :]
    scale = float(np.max(np.abs(np.diag(R[:n])))) if n else 0.0
    X = np.zeros((n, Z.shape[1]))
    for j in range(n - 1, -1, -1):
        piv = R[j, j]
        if abs(piv) <= 1e-13 * scale:
            continue
        acc = Z[j].copy()
        for i in range(j + 1, n):
            acc = acc - R[j, i] * X[i]
        X[j] = acc / piv
    return X
