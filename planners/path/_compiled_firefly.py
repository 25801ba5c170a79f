"""The firefly planner's iteration as compiled kernels (numba), in a fixed
summation order: the attraction moves of eq. 22/23, the re-fits between
control-point counts, the search box, the start-heading pin and the B-spline
sampling (the basis products) of the whole population in one call.

Written as loops in a stated order (no BLAS), so the bits of a firefly run do
not depend on the CPU's BLAS kernels or the thread count; the exponential is
:func:`models._det_math.exp_neg`, not the C library's (whose bits depend on the CPU). The readable statement of the iteration is
:meth:`planners.path.firefly.FireflyPlanner` (its module docstring); the
arrays:

- ``X`` (P, n_max, 3): every firefly's control points in box units
  (``(x - lo) / span``), its first ``counts[i]`` rows used;
- ``refit`` (N, N, n_max, n_max): ``refit[a, b]`` maps the control points of
  a count ``n_lo + b`` spline onto the count ``n_lo + a`` basis (its first
  ``n_lo + a`` rows, ``n_lo + b`` columns; :func:`refit_matrix`);
- ``basis`` (N, m, n_max) with ``first`` / ``last`` (N, m): the sampling
  basis of each count and the band of its non-zero columns per sample;
- ``window`` (N, m) with ``weights`` (N, 4, m) and ``windowed`` (N,)
  (:func:`sampling_windows`): where every band of a count fits in four
  columns (a cubic's), the first of four columns holding it per sample and
  their four weights (zero outside the band), so the samples sharing a knot
  span are one loop over contiguous weights.

Every kernel lives in this one file (numba's cache notices a change only in
the file of the function it compiled).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from models._det_math import exp_neg

#: :func:`models._det_math.source_digest` when these kernels were last compiled against it (numba's cache
#: notices a change only in this file: a change there must change this line; tests/test_det_math.py)
DET_MATH_DIGEST = "0fc723bf1d7a"

__all__ = ["spline_samples", "firefly_iteration", "sampling_bands", "sampling_windows"]


def sampling_bands(basis: np.ndarray):
    """(first, last) (..., m) int64: each row's first and one past its last
    non-zero column of the basis (..., m, n) (an all-zero row: 0, 0)."""
    nz = basis != 0.0
    any_ = nz.any(-1)
    first = np.where(any_, nz.argmax(-1), 0)
    last = np.where(any_, basis.shape[-1] - np.flip(nz, -1).argmax(-1), 0)
    return np.ascontiguousarray(first, np.int64), np.ascontiguousarray(last, np.int64)


def sampling_windows(basis: np.ndarray, first: np.ndarray, last: np.ndarray):
    """(window (..., m) int64, weights (..., 4, m), windowed (...,) bool) of
    the bases (..., m, n) and their bands (:func:`sampling_bands`): for a
    basis whose every band fits in four columns (and n >= 4), the first of
    the four columns ``window`` that hold each sample's band and their
    ``weights`` (the basis' own values, zero outside the band); ``windowed``
    False (and zero tables) where a band does not fit."""
    lead = basis.shape[:-2]
    m = basis.shape[-2]
    window = np.zeros(lead + (m,), np.int64)
    weights = np.zeros(lead + (4, m))
    windowed = np.zeros(lead, np.bool_)
    for idx in np.ndindex(*lead):
        cols = np.nonzero(basis[idx].any(axis=0))[0]
        width = int(cols[-1]) + 1 if cols.size else 0  # the count's columns in use
        if width < 4 or (last[idx] - first[idx]).max(initial=0) > 4:
            continue
        start = np.minimum(first[idx], width - 4)
        rows = np.arange(m)
        for k in range(4):
            col = basis[idx][rows, start + k]
            inside = (start + k >= first[idx]) & (start + k < last[idx])
            weights[idx + (k,)] = np.where(inside, col, 0.0)
        window[idx] = start
        windowed[idx] = True
    return np.ascontiguousarray(window), np.ascontiguousarray(weights), windowed


@njit(cache=True, error_model="numpy", inline="always")
def _sample_banded(C, B, first, last, out):
    """out (m, 3) m: the spline of control points C (n, 3) m sampled by the
    basis B (m, >= n): each sample the sum over its band of non-zero columns,
    in column order, from 0.0."""
    for s in range(B.shape[0]):
        a = first[s]
        b = last[s]
        for c in range(3):
            acc = 0.0
            for k in range(a, b):
                acc += B[s, k] * C[k, c]
            out[s, c] = acc


@njit(cache=True, error_model="numpy", inline="always")
def _sample_one(C, B, first, last, window, weights, windowed, out):
    """out (m, 3) m: the spline of control points C (n, 3) m sampled by the
    basis B (m, >= n) with its bands (first, last) and, where ``windowed``,
    its four-column windows (:func:`sampling_windows`): each sample the sum
    over its band in column order from 0.0 (a window's zero weights add
    +-0.0, which changes no sum: the sums start at +0.0 and round to
    nearest, so they are never -0.0). With windows, the samples of one knot
    span are one loop over contiguous weights, the span's twelve control
    coordinates held as scalars."""
    if not windowed:
        _sample_banded(C, B, first, last, out)
        return
    m = B.shape[0]
    w0 = weights[0]
    w1 = weights[1]
    w2 = weights[2]
    w3 = weights[3]
    s0 = 0
    while s0 < m:
        a = window[s0]
        s1 = s0 + 1
        while s1 < m and window[s1] == a:
            s1 += 1
        x0, x1, x2, x3 = C[a, 0], C[a + 1, 0], C[a + 2, 0], C[a + 3, 0]
        y0, y1, y2, y3 = C[a, 1], C[a + 1, 1], C[a + 2, 1], C[a + 3, 1]
        z0, z1, z2, z3 = C[a, 2], C[a + 1, 2], C[a + 2, 2], C[a + 3, 2]
        v0 = w0[s0:s1]
        v1 = w1[s0:s1]
        v2 = w2[s0:s1]
        v3 = w3[s0:s1]
        dst = out[s0:s1]
        for q in range(s1 - s0):  # (indices from 0: no negative-index wrap to check)
            a0 = v0[q]
            a1 = v1[q]
            a2 = v2[q]
            a3 = v3[q]
            dst[q, 0] = (((0.0 + a0 * x0) + a1 * x1) + a2 * x2) + a3 * x3
            dst[q, 1] = (((0.0 + a0 * y0) + a1 * y1) + a2 * y2) + a3 * y3
            dst[q, 2] = (((0.0 + a0 * z0) + a1 * z1) + a2 * z2) + a3 * z3
        s0 = s1


@njit(cache=True, error_model="numpy", nogil=True)
def spline_samples(C, B, first, last, window, weights, windowed, out):
    """out (M, m, 3) m: the samples of the splines C (M, n, 3) m (one count n)
    through the basis B (m, n), its bands (:func:`sampling_bands`) and
    windows (:func:`sampling_windows`)."""
    for i in range(C.shape[0]):
        _sample_one(C[i], B, first, last, window, weights, windowed, out[i])


@njit(cache=True, error_model="numpy", inline="always")
def _refit_interior(X, counts, refit, n_lo, n, R, RT):
    """R (3 (n - 2), P) and its transpose RT (P, 3 (n - 2)): every firefly's
    control points re-fitted onto the n-point basis, its interior rows
    flattened (x, y, z of row 1, then row 2, ...) in column j of R, row j of
    RT (a firefly of count n is itself, exactly)."""
    for j in range(X.shape[0]):
        mj = counts[j]
        if mj == n:
            for a in range(n - 2):
                for c in range(3):
                    R[3 * a + c, j] = X[j, a + 1, c]
                    RT[j, 3 * a + c] = X[j, a + 1, c]
            continue
        Qm = refit[n - n_lo, mj - n_lo]
        for a in range(n - 2):
            for c in range(3):
                acc = 0.0
                for k in range(mj):
                    acc += Qm[a + 1, k] * X[j, k, c]
                R[3 * a + c, j] = acc
                RT[j, 3 * a + c] = acc


@njit(cache=True, error_model="numpy", inline="always")
def _attracted_by(cost, D2, i, neighbours, mask, buf):
    """mask (P,): the fireflies brighter than i that attract it (all of them,
    or the ``neighbours`` nearest by D2 when 0 < neighbours < P); returns
    how many."""
    P = cost.shape[0]
    count = 0
    for j in range(P):
        mask[j] = cost[j] < cost[i]
        count += mask[j]
    if 0 < neighbours < P and count > neighbours:
        for j in range(P):
            buf[j] = D2[j] if mask[j] else math.inf
        kth = np.sort(buf)[neighbours - 1]
        count = 0
        for j in range(P):
            mask[j] = mask[j] and D2[j] <= kth
            count += mask[j]
    return count


@njit(cache=True, error_model="numpy", inline="always")
def _attraction_step(RT, xi, att, bet, na, d, step):
    """step (d,): ``sum_q bet[q] (RT[att[q]] - xi)`` over the attracting
    fireflies q < na in order, each coordinate's sum from 0.0. The d = 3 (n -
    2) coordinates go one control point (x, y, z) at a time, its three sums
    held as scalars (independent chains, no store between the terms)."""
    for t0 in range(0, d, 3):
        x0 = xi[t0]
        x1 = xi[t0 + 1]
        x2 = xi[t0 + 2]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for q in range(na):
            row = RT[att[q]]
            be = bet[q]
            s0 += be * (row[t0] - x0)
            s1 += be * (row[t0 + 1] - x1)
            s2 += be * (row[t0 + 2] - x2)
        step[t0] = s0
        step[t0 + 1] = s1
        step[t0 + 2] = s2


@njit(cache=True, error_model="numpy", inline="always")
def _pin(C1, p0, h, d_min, t_box):
    """Move the second control point C1 (3,) m onto the heading ray p0 + d h
    (planners.path.candidates.pin_start_heading), its distance along the ray
    kept within [d_min, t_box]; its depth unchanged."""
    d = (C1[0] - p0[0]) * h[0] + (C1[1] - p0[1]) * h[1]
    d = d if d > d_min else d_min
    d = d if d < t_box else t_box
    C1[0] = p0[0] + d * h[0]
    C1[1] = p0[1] + d * h[1]


@njit(cache=True, error_model="numpy", nogil=True)
def firefly_iteration(X, counts, n_lo, refit, cost, beta0, epsilon, alpha_t, noise, neighbours, lo, span, pin,
                      p0, h, d_min, t_box, basis, first, last, window, weights, windowed, X_new, S_new):
    """One iteration's moves: X_new (P, n_max, 3) box units and the samples
    S_new (P, m, 3) m of the moved fireflies.

    Firefly i (count n) is attracted by every brighter j, re-fitted onto its
    basis (R_j): ``beta_ij = beta0 exp(-epsilon |X_i - R_j|^2)``, the move
    ``sum_j beta_ij (R_j - X_i) / max(1, #attracting)`` (j ascending) plus
    ``alpha_t (noise - 1/2)``, clipped to the box [0, 1]; its ends stay.
    ``noise`` (sum (counts - 2) * 3,): uniform draws, firefly by firefly,
    row by row. With ``pin`` the second control point is put on the heading
    ray (``d_min`` per count, index n - n_lo). Then each path's samples
    (the bases' bands and windows, :func:`sampling_windows`)."""
    P = X.shape[0]
    n_max = X.shape[1]
    R = np.empty((max(3 * (n_max - 2), 1), P))
    RT = np.empty((P, max(3 * (n_max - 2), 1)))
    att = np.empty(P, np.int64)
    bet = np.empty(P)
    D2 = np.empty(P)
    mask = np.empty(P, np.bool_)
    buf = np.empty(P)
    xi = np.empty(max(3 * (n_max - 2), 1))
    step = np.empty(max(3 * (n_max - 2), 1))
    C = np.empty((n_max, 3))
    off = np.zeros(P + 1, np.int64)
    for i in range(P):
        off[i + 1] = off[i] + (counts[i] - 2) * 3
    for n in range(n_lo, n_lo + refit.shape[0]):
        have = False
        for i in range(P):
            have |= counts[i] == n
        if not have:
            continue
        d = 3 * (n - 2)
        _refit_interior(X, counts, refit, n_lo, n, R, RT)
        for i in range(P):
            if counts[i] != n:
                continue
            for a in range(n - 2):
                for c in range(3):
                    xi[3 * a + c] = X[i, a + 1, c]
            for j in range(P):  # |X_i - R_j|^2, summed over t in order (the loop over j vectorises)
                D2[j] = 0.0
            for t in range(d):
                x = xi[t]
                Rt = R[t]
                for j in range(P):
                    e = x - Rt[j]
                    D2[j] += e * e
            k = _attracted_by(cost, D2, i, neighbours, mask, buf)
            nb = k if k > 1 else 1
            na = 0
            for j in range(P):  # the attracting fireflies (j ascending) and their attractions
                if mask[j]:
                    att[na] = j
                    bet[na] = beta0 * exp_neg(-epsilon * D2[j])
                    na += 1
            _attraction_step(RT, xi, att, bet, na, d, step)
            at = off[i]
            for c in range(3):
                X_new[i, 0, c] = X[i, 0, c]
                X_new[i, n - 1, c] = X[i, n - 1, c]
            for a in range(n - 2):
                for c in range(3):
                    t = 3 * a + c
                    y = xi[t] + (step[t] / nb + alpha_t * (noise[at + t] - 0.5))
                    X_new[i, a + 1, c] = 0.0 if y < 0.0 else (1.0 if y > 1.0 else y)
            for a in range(n, n_max):
                for c in range(3):
                    X_new[i, a, c] = X[i, a, c]
            if pin and n >= 3:  # in metres, then back to box units
                for c in range(3):
                    C[1, c] = lo[c] + X_new[i, 1, c] * span[c]
                _pin(C[1], p0, h, d_min[n - n_lo], t_box)
                for c in range(2):
                    X_new[i, 1, c] = (C[1, c] - lo[c]) / span[c]
            for a in range(n):  # the path in metres, sampled
                for c in range(3):
                    C[a, c] = lo[c] + X_new[i, a, c] * span[c]
            b = n - n_lo
            _sample_one(C, basis[b], first[b], last[b], window[b], weights[b], windowed[b], S_new[i])
