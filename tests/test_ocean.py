"""Current fields: formulas at known points, structure, evolution, casadi parity."""
import math

import casadi as ca
import numpy as np
import pytest

from models.ocean import (
    LAMB_PEAK_FACTOR,
    GriddedCurrent,
    LambVortexField,
    ShearCurrent,
    SumField,
    UniformCurrent,
    lamb_oseen_velocity,
)


def casadi_eval(field, pts, ts, t_window=None):
    x, y, z, t = (ca.MX.sym(n) for n in "xyzt")
    f = ca.Function("f", [x, y, z, t], [field.casadi_velocity(x, y, z, t, t_window)])
    return np.array([np.array(f(*p, tt)).ravel() for p, tt in zip(pts, ts)])


def one_vortex(**kw):
    return LambVortexField([[1000.0, 2000.0]], [15000.0], [300.0], **kw)


def test_uniform_and_shear_values():
    pts = np.array([[0, 0, 0], [10, 250, 50.0]])
    assert np.allclose(UniformCurrent(0.8, -0.5).velocity(pts), [[0.8, -0.5, 0]] * 2)
    assert np.allclose(ShearCurrent(5e-4).velocity(pts), [[0, 0, 0], [0.125, 0, 0]])
    s = SumField((UniformCurrent(0.1, 0.2), ShearCurrent(1e-3)))
    assert np.allclose(s.velocity(pts)[1], [0.35, 0.2, 0])


def test_lamb_matches_eq6_at_chosen_points():
    f = one_vortex()
    G, l, x0, y0 = 15000.0, 300.0, 1000.0, 2000.0
    for (x, y) in [(1300.0, 2000.0), (1000.0, 1500.0), (800.0, 2600.0)]:
        r2 = (x - x0) ** 2 + (y - y0) ** 2
        fac = G / (2 * math.pi * r2) * (1 - math.exp(-r2 / l ** 2))
        u, v, w = f.velocity([[x, y, 10.0]])[0]
        assert u == pytest.approx(-fac * (y - y0), rel=1e-12)
        assert v == pytest.approx(fac * (x - x0), rel=1e-12)
        assert w == 0.0
    # zero (not NaN) at the centre
    assert np.allclose(f.velocity([[x0, y0, 0.0]]), 0.0)


def test_lamb_peak_speed_factor():
    G, l = 15000.0, 300.0
    r = np.linspace(1, 2000, 200001)
    u, v, _ = lamb_oseen_velocity(r, np.zeros_like(r), np.array([0.0]), np.array([0.0]),
                                  np.array([G]), np.array([l]))
    speed = np.hypot(u, v)
    assert speed.max() == pytest.approx(LAMB_PEAK_FACTOR * G / (2 * math.pi * l), rel=1e-6)
    assert r[speed.argmax()] == pytest.approx(1.1209 * l, rel=1e-3)


def test_vertical_component_scaled_by_gamma():
    f = one_vortex(gamma=0.1)
    u, v, w = f.velocity([[1000.0, 2000.0, 0.0]])[0]
    assert w == pytest.approx(0.1 * 15000.0 / (2 * math.pi * 300.0), rel=1e-12)


def test_two_dimensional_field_is_divergence_free():
    rng = np.random.default_rng(3)
    f = LambVortexField.random(rng, (0, 3500), (0, 3500), n_vortices=(5, 5), max_speed=2.0)
    pts = np.column_stack([rng.uniform(200, 3300, 200), rng.uniform(200, 3300, 200), np.zeros(200)])
    h = 0.01
    ex, ey = np.array([h, 0, 0]), np.array([0, h, 0])
    du = (f.velocity(pts + ex)[:, 0] - f.velocity(pts - ex)[:, 0]) / (2 * h)
    dv = (f.velocity(pts + ey)[:, 1] - f.velocity(pts - ey)[:, 1]) / (2 * h)
    scale = np.abs(du).max() + np.abs(dv).max()
    assert np.abs(du + dv).max() < 1e-6 * scale


def test_plain_field_is_same_at_every_depth_and_time():
    f = LambVortexField([[500, 500], [2000, 1500]], [8000, -12000], [250, 400],
                        gamma=0.0, evolve=False, depth_variation=0.0)
    assert f.steady
    p = np.array([[700.0, 900.0, 0.0]])
    ref = f.velocity(p, 0.0)
    for z, t in [(50.0, 0.0), (100.0, 5000.0), (20.0, 1e5)]:
        assert np.array_equal(f.velocity(p * [1, 1, 0] + [0, 0, z], t), ref)


def test_evolution_is_seeded_continuous_and_changes_the_field():
    kw = dict(evolve=True, update_rate=3.0, centre_step_m=100.0, seed=5)
    a, b = one_vortex(**kw), one_vortex(**kw)
    c = one_vortex(**{**kw, "seed": 6})
    p = np.array([[1200.0, 2100.0, 10.0]])
    ts = np.linspace(0, 7200, 721)
    va = a.velocity(np.repeat(p, len(ts), 0), ts)
    assert np.array_equal(va, b.velocity(np.repeat(p, len(ts), 0), ts))
    assert not np.allclose(va, c.velocity(np.repeat(p, len(ts), 0), ts))
    assert np.abs(va[-1] - va[0]).max() > 1e-3  # it evolves
    assert np.abs(np.diff(va, axis=0)).max() < 0.05  # no jumps (10 s steps)
    # the random walk runs at the update period: parameters are the snapshots at its multiples
    c1, g1, r1 = a._snapshot(1)
    prm = a.parameters(np.array([1200.0]), np.array([0.0]))
    assert prm[0, 0, 0] == pytest.approx(c1[0, 0]) and prm[2, 0, 0] == pytest.approx(g1[0])


def test_depth_layers_change_gradually():
    f = one_vortex(depth_variation=0.3, n_layers=5, depth_range=(0, 100))
    zs = np.linspace(0, 100, 101)
    pts = np.column_stack([np.full(101, 1250.0), np.full(101, 2050.0), zs])
    v = f.velocity(pts)
    assert not np.allclose(v[0], v[-1])
    assert np.abs(np.diff(v, axis=0)).max() < 0.05 * np.abs(v).max()  # per metre of depth


@pytest.mark.parametrize("field", [
    UniformCurrent(0.3, -0.2, 0.01),
    ShearCurrent(7e-4),
    one_vortex(gamma=0.1),
    one_vortex(gamma=0.05, evolve=True, depth_variation=0.2, seed=2),
])
def test_casadi_matches_numpy(field):
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(500, 1500, 6), rng.uniform(1500, 2500, 6), rng.uniform(0, 100, 6)])
    ts = rng.uniform(0, 4000, 6)
    assert np.allclose(casadi_eval(field, pts, ts, (0, 4000)), field.velocity(pts, ts), atol=1e-9)


def test_random_draw_stays_below_max_speed():
    for seed in range(5):
        rng = np.random.default_rng(seed)
        f = LambVortexField.random(rng, (0, 3500), (0, 3500), max_speed=1.5)
        assert 3 <= len(f.radii) <= 6
        assert f.max_speed((0, 3500), (0, 3500), n=120) <= 1.5 * 1.02


def test_gridded_is_exact_for_linear_fields_and_keeps_nan():
    t = np.array([0.0, 1000.0])
    z = np.array([0.0, 50.0, 100.0])
    y = np.linspace(0, 1000, 5)
    x = np.linspace(0, 2000, 9)
    T, Z, Y, X = np.meshgrid(t, z, y, x, indexing="ij")
    u = 0.1 + 1e-4 * X - 2e-4 * Y + 1e-3 * Z + 1e-4 * T
    v = -0.2 + 3e-4 * X
    g = GriddedCurrent(t, z, y, x, u, v)
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(0, 2000, 50), rng.uniform(0, 1000, 50), rng.uniform(0, 100, 50)])
    ts = rng.uniform(0, 1000, 50)
    c = g.velocity(pts, ts)
    assert np.allclose(c[:, 0], 0.1 + 1e-4 * pts[:, 0] - 2e-4 * pts[:, 1] + 1e-3 * pts[:, 2] + 1e-4 * ts)
    assert np.allclose(c[:, 1], -0.2 + 3e-4 * pts[:, 0])
    assert np.allclose(casadi_eval(g, pts[:5], ts[:5]), c[:5])
    u2 = u.copy()
    u2[:, :, 2, 4] = np.nan
    g2 = GriddedCurrent(t, z, y, x, u2, v)
    assert np.isnan(g2.velocity([[1000.0, 500.0, 10.0]], 10.0)[0, 0])
    # constant along axes of length one, clamped outside
    g1 = GriddedCurrent([0.0], [0.0], y, x, u[:1, :1], v[:1, :1])
    assert np.allclose(g1.velocity([[5000.0, 500.0, 80.0]], 99.0)[0, 0], 0.1 + 1e-4 * 2000 - 2e-4 * 500)


@pytest.mark.parametrize("kw", [dict(), dict(evolve=True), dict(depth_variation=0.3),
                                dict(evolve=True, depth_variation=0.2, gamma=0.1)])
def test_compiled_kernel_matches_the_numpy_definition(kw):
    rng = np.random.default_rng(4)
    f = LambVortexField.random(rng, (0, 3500), (0, 3500), n_vortices=(6, 6), max_speed=2.0, seed=3, **kw)
    pts = np.column_stack([rng.uniform(-500, 4000, 3000), rng.uniform(-500, 4000, 3000), rng.uniform(-10, 120, 3000)])
    ts = rng.uniform(-100, 9000, 3000)
    assert np.allclose(f.velocity(pts, ts), f.velocity_reference(pts, ts), rtol=1e-12, atol=1e-13)


def test_evolving_random_field_stays_below_its_cap():
    rng = np.random.default_rng(11)
    f = LambVortexField.random(rng, (0, 3500), (0, 3500), max_speed=1.5, evolve=True, update_rate=6.0,
                               strength_step=0.3, radius_step_m=60.0, seed=2)
    for k in (5, 20, 60):
        c, g, r = f._snapshot(k)
        assert (LAMB_PEAK_FACTOR * np.abs(g) / (2 * math.pi * r) <= 1.5 + 1e-9).all()
