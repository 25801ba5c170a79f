"""The compiled firefly iteration (planners.path._compiled_firefly) against
plain statements of what it computes: the spline samples are the basis
products (models.linalg's fixed order), the four-column windows the bands'
sums bit for bit, and one iteration's moves the eq. 22/23 loop written out in
Python in the kernel's stated order, bit for bit."""

import numpy as np
import pytest

from models import linalg
from models._det_math import exp_neg
from models.spline import basis_matrix
from planners.path._compiled_firefly import firefly_iteration, spline_samples
from planners.path.firefly import _kernel_tables, spline_points


@pytest.mark.parametrize("n", [3, 4, 5, 8])
def test_spline_samples_are_the_basis_products(n):
    rng = np.random.default_rng(n)
    C = rng.uniform(-3000, 3000, (6, n, 3))
    C[1, :, 2] = -0.0
    got = spline_points(C, 57)
    np.testing.assert_array_equal(got, linalg.matmul(basis_matrix(n, 57), C))
    _, basis, first, last, window, weights, windowed = _kernel_tables(n, n, 57)
    assert bool(windowed[0]) == (n >= 4)
    banded = np.empty_like(got)  # the bands' sums without windows: the same bits
    spline_samples(np.ascontiguousarray(C), basis[0], first[0], last[0], window[0], weights[0], False, banded)
    assert banded.tobytes() == got.tobytes()


def _reference_iteration(X, counts, n_lo, refit, cost, beta0, eps, alpha_t, noise, lo, span, basis, first, last):
    """Eq. 22/23 as the kernel states it (no neighbours, no heading pin), in Python."""
    P, n_max, _ = X.shape
    X_new = X.copy()
    S = np.empty((P, basis.shape[1], 3))
    off = np.concatenate([[0], np.cumsum((counts - 2) * 3)])
    for i in range(P):
        n = int(counts[i])
        d = 3 * (n - 2)
        R = np.empty((P, d))
        for j in range(P):
            for a in range(n - 2):
                for c in range(3):
                    if counts[j] == n:
                        R[j, 3 * a + c] = X[j, a + 1, c]
                    else:
                        acc = 0.0
                        for k in range(int(counts[j])):
                            acc += refit[n - n_lo, counts[j] - n_lo][a + 1, k] * X[j, k, c]
                        R[j, 3 * a + c] = acc
        xi = X[i, 1:n - 1].reshape(-1)
        step = [0.0] * d
        brighter = [j for j in range(P) if cost[j] < cost[i]]
        for j in brighter:
            D2 = 0.0
            for t in range(d):
                D2 += (xi[t] - R[j, t]) * (xi[t] - R[j, t])
            beta = beta0 * exp_neg(-eps * D2)  # the kernels' exponential (models._det_math), not the C library's
            for t in range(d):
                step[t] += beta * (R[j, t] - xi[t])
        nb = max(len(brighter), 1)
        for t in range(d):
            y = xi[t] + (step[t] / nb + alpha_t * (noise[off[i] + t] - 0.5))
            X_new[i, 1 + t // 3, t % 3] = min(max(y, 0.0), 1.0)
        Cm = lo + X_new[i, :n] * span
        b = n - n_lo
        for s in range(basis.shape[1]):
            for c in range(3):
                acc = 0.0
                for k in range(first[b, s], last[b, s]):
                    acc += basis[b, s, k] * Cm[k, c]
                S[i, s, c] = acc
    return X_new, S


def test_one_iteration_is_the_stated_loop_bit_for_bit():
    rng = np.random.default_rng(5)
    P, n_lo, n_hi, m = 9, 5, 8, 23
    counts = np.sort(rng.integers(n_lo, n_hi + 1, P)).astype(np.int64)
    X = rng.random((P, n_hi, 3))
    cost = rng.uniform(900, 1100, P)
    cost[4] = cost[2]  # a tie attracts neither way
    refit, basis, first, last, window, weights, windowed = _kernel_tables(n_lo, n_hi, m)
    noise = rng.random(int(((counts - 2) * 3).sum()))
    lo, span = np.array([0.0, -500.0, 0.0]), np.array([3500.0, 3000.0, 100.0])
    X_new, S_new = np.empty_like(X), np.empty((P, m, 3))
    firefly_iteration(X, counts, n_lo, refit, cost, 2.0, 1.0, 0.3, noise, 0, lo, span, False, np.zeros(3),
                      np.array([1.0, 0.0, 0.0]), np.zeros(n_hi - n_lo + 1), 0.0, basis, first, last, window,
                      weights, windowed, X_new, S_new)
    X_ref, S_ref = _reference_iteration(X, counts, n_lo, refit, cost, 2.0, 1.0, 0.3, noise, lo, span, basis, first,
                                        last)
    for i in range(P):
        n = counts[i]
        assert X_new[i, :n].tobytes() == X_ref[i, :n].tobytes(), i
    np.testing.assert_array_equal(S_new, S_ref)  # the windows' sums: equal values (+-0.0 alike)
    assert not np.array_equal(X_new, X)  # the fireflies moved
