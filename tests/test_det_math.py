"""The kernels' own transcendental functions (models/_det_math.py): within a few ulp of the exact value on
the ranges the kernels use, the C library's edge cases of atan2, and every kernel module compiled against the
current source (numba's cache would otherwise keep code compiled from an older one).
(tests/test_determinism.py checks that the bits do not change with glibc's variants.)"""
import importlib
import math

import numba
import numpy as np
import pytest

from models import _det_math as D


@numba.njit
def _all(x, y, out):
    for i in range(len(x)):
        out[0, i] = D.exp_neg(-abs(x[i]))
        out[1, i] = D.expm1_neg(-abs(x[i]) * 0.05)
        out[2, i] = D.expm1_neg(-abs(x[i]) * 1e-6)
        out[3, i] = D.atan2(y[i], x[i])
        out[4, i] = D.tan(x[i] * 0.039)  # |x| < pi / 2: the kernels' half turns and pitch limits


def test_within_a_few_ulp_of_the_exact_values():
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-40.0, 40.0, 100_000), rng.normal(0.0, 1e-3, 20_000)])  # |x| <= 40
    y = np.concatenate([rng.uniform(-40.0, 40.0, 100_000), rng.normal(0.0, 1.0, 20_000)])
    out = np.empty((5, len(x)))
    _all(x, y, out)
    exact = [np.exp(-abs(x)), np.expm1(-abs(x) * 0.05), np.expm1(-abs(x) * 1e-6), np.arctan2(y, x), np.tan(x * 0.039)]
    for name, got, ref, bound in zip(("exp", "expm1", "expm1 near 0", "atan2", "tan"), out, exact, (1, 1, 1, 2, 3)):
        ulp = np.abs(got - ref) / np.spacing(np.abs(ref))  # numpy's own functions: within 1 ulp themselves
        assert ulp.max() <= bound + 1, (name, ulp.max())
        assert ulp.mean() < 0.5, (name, ulp.mean())


@pytest.mark.parametrize("y,x", [(0.0, 1.0), (-0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, 0.0),
                                 (0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (1e-300, -1.0), (1.0, 1.0),
                                 (1.0, -1.0), (-1.0, -1.0), (3.0, 1e-300), (1e300, 1e-300)])
def test_atan2_keeps_the_c_librarys_signs_and_quadrants(y, x):
    got = numba.njit(lambda a, b: D.atan2(a, b))(y, x)
    assert got == pytest.approx(math.atan2(y, x), rel=4e-16, abs=0.0) and \
        math.copysign(1.0, got) == math.copysign(1.0, math.atan2(y, x))


def test_exp_reaches_its_floor_and_tan_its_large_arguments():
    f = numba.njit(lambda v: (D.exp_neg(v), D.expm1_neg(v), D.tan(v)))
    assert f(-800.0)[0] == pytest.approx(math.exp(-708.0), rel=1e-15) and f(-800.0)[1] == -1.0
    assert f(0.0) == (1.0, 0.0, 0.0)
    for v in (1.5, 1.5707963, 10.0, -123.4, 1e5):  # beyond pi/2: the reduction's 1e-16 rad
        assert f(v)[2] == pytest.approx(math.tan(v), rel=1e-16 / abs(math.cos(v)) + 1e-15)


@pytest.mark.parametrize("name", D.DEPENDENTS)
def test_every_kernel_module_states_the_current_source(name):
    """numba's cache notices a change only in the file of the function it compiled: a module that compiles
    these functions into its kernels states the digest it was compiled against, so that a change to
    models/_det_math.py must change it (and so the module's cached code) too."""
    assert importlib.import_module(name).DET_MATH_DIGEST == D.source_digest(), \
        f"{name}.DET_MATH_DIGEST: set it to {D.source_digest()!r} (models/_det_math.py changed)"


def test_exp_and_log_within_an_ulp_everywhere():
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-745.0, 709.7, 100_000), rng.normal(0.0, 1e-3, 10_000)])
    p = np.ldexp(rng.uniform(0.5, 1.0, 100_000), rng.integers(-1070, 1024, 100_000))  # subnormals to the top
    got = numba.njit(lambda a, b: ([D.exp(v) for v in a], [D.log(v) for v in b]))(x, p)
    for got_, ref in ((np.array(got[0]), np.exp(x)), (np.array(got[1]), np.log(p))):
        ulp = np.abs(got_ - ref) / np.spacing(np.abs(ref))
        assert ulp.max() <= 2 and ulp.mean() < 0.5, (ulp.max(), ulp.mean())
    f = numba.njit(lambda v: (D.exp(v), D.log(v)))
    assert f(0.0) == (1.0, -math.inf) and f(1.0)[1] == 0.0 and f(math.inf) == (math.inf, math.inf)
    assert f(-math.inf)[0] == 0.0 and math.isnan(f(-1.0)[1]) and all(math.isnan(v) for v in f(math.nan))
    assert f(710.0)[0] == math.inf and f(-746.0)[0] == 0.0


def test_the_numpy_style_functions_take_any_shape_and_scalars():
    from models import det_numpy as dn

    y = np.linspace(-3.0, 3.0, 12).reshape(3, 4)
    assert dn.arctan2(y, -1.0).shape == (3, 4) and isinstance(dn.exp(0.5), float)
    assert np.allclose(dn.arctan2(y, -1.0), np.arctan2(y, -1.0), rtol=1e-15, atol=0.0)
    assert np.allclose(dn.tan(y * 0.5), np.tan(y * 0.5), rtol=1e-15, atol=0.0)
    x = np.array([0.0, 0.25, 3.0, np.inf])
    assert dn.power(x, 1.5)[[0, 3]].tolist() == [0.0, math.inf] and np.allclose(dn.power(x, 1.5), x ** 1.5, rtol=1e-14)
    assert dn.power(x, 2.0).tolist() == (x * x).tolist() and dn.power(x, 0.5).tolist() == np.sqrt(x).tolist()
    assert np.array_equal(dn.log(dn.exp(np.array([[-1.0], [2.0]]))), [[-1.0], [2.0]])
