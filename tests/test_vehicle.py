"""The travel-time law against cases with known answers."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from models.ocean import GriddedCurrent, ShearCurrent, UniformCurrent
from models.spline import straight_control_points
from models.vehicle import (
    MIN_GROUND_SPEED_FRACTION,
    body_velocity,
    ground_speed,
    straight_uniform_time,
    travel_time,
)

V = 2.5


def line(a, b, n=200):
    return straight_control_points(a, b, n)


def test_uniform_closed_form_example():
    t = travel_time(line([0, 0, 0], [3000, 1000, 0]), UniformCurrent(0.8, -0.5), V).time_s
    assert t == pytest.approx(1056.6659027873645, rel=1e-9)
    assert straight_uniform_time([3000, 1000, 0], [0.8, -0.5, 0], V) == pytest.approx(1056.6659, abs=1e-4)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(u=st.floats(-1.7, 1.7), v=st.floats(-1.7, 1.7), dx=st.floats(-5000, 5000), dy=st.floats(-5000, 5000))
def test_uniform_matches_closed_form(u, v, dx, dy):
    L = math.hypot(dx, dy)
    if L < 1.0:
        return
    tt = travel_time(line([0, 0, 5], [dx, dy, 5], 50), UniformCurrent(u, v), V)
    exact = straight_uniform_time([dx, dy, 0], [u, v, 0], V)
    if L / exact < MIN_GROUND_SPEED_FRACTION * V:
        # a head current leaving less than the crawl speed over ground: infeasible by the law's definition
        assert not tt.feasible and tt.infeasible_m > 0 and np.isfinite(tt.time_s)
        return
    assert tt.feasible.all()
    assert tt.time_s == pytest.approx(exact, rel=1e-9)


def test_head_current_below_crawl_speed_is_infeasible():
    """|c| = 2.39 m/s straight against the leg: g = 0.114 m/s < 5 % of V."""
    c = 1.6875
    tt = travel_time(line([0, 0, 5], [-1000, -1000, 5], 50), UniformCurrent(c, c), V)
    assert not tt.feasible and tt.infeasible_m > 0
    # every piece is charged at the crawl speed, never at the (tiny, positive) true ground speed
    assert tt.time_s == pytest.approx(math.hypot(1000, 1000) / (MIN_GROUND_SPEED_FRACTION * V), rel=1e-9)


def test_cross_current_stronger_than_v_is_a_violation_not_nan():
    tt = travel_time(line([0, 0, 0], [3000, 0, 0]), UniformCurrent(0.0, 3.0), V)
    assert not tt.feasible
    assert np.isfinite(tt.time_s) and tt.time_s > 0
    assert tt.infeasible_m > 0
    assert tt.time_s == pytest.approx(3000 / (MIN_GROUND_SPEED_FRACTION * V))
    # a head current equal to V: g = 0, also infeasible
    assert not travel_time(line([0, 0, 0], [3000, 0, 0]), UniformCurrent(-V, 0.0), V).feasible
    # unknown current (NaN, e.g. a fill value) is infeasible too
    g, ok, excess = ground_speed(np.array([[1.0, 0, 0]]), np.array([[np.nan, 0, 0]]), V)
    assert not ok[0] and excess[0] > 0 and np.isfinite(g[0])


def test_straight_line_in_shear_at_zero_current():
    tt = travel_time(line([0, 0, 10], [3000, 0, 10]), ShearCurrent(5e-4), V)
    assert tt.time_s == pytest.approx(1200.0, rel=1e-12)


def zermelo_optimal_track(a=5e-4, L=3000.0, n=4001):
    """Zermelo's analytic optimum in u = a y: tan(theta) decreases at rate a."""
    def end_x(th0):
        T = 2 * math.tan(th0) / a
        sol = solve_ivp(lambda t, s: [V * math.cos(math.atan(math.tan(th0) - a * t)) + a * s[1],
                                      V * math.sin(math.atan(math.tan(th0) - a * t))],
                        (0, T), [0.0, 0.0], rtol=1e-11, atol=1e-9, dense_output=True)
        return sol, T

    th0 = brentq(lambda th: end_x(th)[0].y[0, -1] - L, 0.05, 0.6, xtol=1e-14)
    sol, T = end_x(th0)
    ts = np.linspace(0, T, n)
    xy = sol.sol(ts).T
    return np.column_stack([xy, np.full(n, 10.0)]), T


def test_zermelo_analytic_optimum_through_the_law():
    track, T = zermelo_optimal_track()
    assert T == pytest.approx(1182.9748, abs=1e-3)
    tt = travel_time(track, ShearCurrent(5e-4), V)
    assert tt.time_s == pytest.approx(T, rel=1e-5)


def test_time_varying_current_uses_arrival_times():
    # u = k t along x: x(t) = V t + k t^2 / 2
    k = 2e-4
    t_axis = np.array([0.0, 20000.0])
    shape = (2, 1, 2, 2)
    u = np.broadcast_to((k * t_axis)[:, None, None, None], shape)
    g = GriddedCurrent(t_axis, [0.0], [-10.0, 10.0], [-10.0, 5000.0], u, np.zeros(shape))
    L = 4000.0
    exact = (-V + math.sqrt(V * V + 2 * k * L)) / k
    tt = travel_time(line([0, 0, 0], [L, 0, 0], 400), g, V)
    assert tt.time_s == pytest.approx(exact, abs=0.05)
    # starting later, the current is stronger
    later = travel_time(line([0, 0, 0], [L, 0, 0], 400), g, V, t0=1000.0).time_s
    assert later < tt.time_s


def test_batches_of_paths():
    pts = np.stack([line([0, 0, 0], [3000, 1000, 0]), line([0, 0, 0], [1000, 3000, 0])])
    tt = travel_time(pts, UniformCurrent(0.8, -0.5), V)
    assert tt.time_s.shape == (2,) and tt.arrival_s.shape == (2, 200)
    assert tt.time_s[1] == pytest.approx(straight_uniform_time([1000, 3000, 0], [0.8, -0.5, 0], V))


def test_body_velocity_eq9():
    assert np.allclose(body_velocity(math.pi / 2, 0.0, 1.0), [0, 1, 0], atol=1e-12)
    # pitch up (positive theta) decreases depth (z down)
    assert body_velocity(0.0, math.radians(30), 2.0)[2] == pytest.approx(-1.0)
    assert np.allclose(body_velocity(0.0, 0.0, 0.0, sway=1.0), [0, 1, 0])


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_a_paths_time_in_an_evolving_field_does_not_depend_on_the_paths_evaluated_with_it(backend):
    """Each path's fixed-point passes stop on their own: a short path in a weak part of the field settles in
    fewer passes than a long one through the vortices, and its time is the same, to the last bit, whether it
    is evaluated alone or in a batch (with one criterion over the whole batch it would take more passes
    there, and a slightly different time)."""
    from models.ocean import LambVortexField

    rng = np.random.default_rng(11)
    field = LambVortexField.random(rng, (0, 4000), (0, 4000), n_vortices=(5, 5), max_speed=1.8, gamma=0.1,
                                   depth_variation=0.2, evolve=True, seed=3)
    long_ = np.linspace([0.0, 0.0, 10.0], [4000.0, 4000.0, 30.0], 300)
    short = np.linspace([0.0, 3900.0, 10.0], [60.0, 3960.0, 10.0], 300)
    wavy = long_ + np.column_stack([np.zeros(300), 300 * np.sin(np.linspace(0, 9, 300)), np.zeros(300)])
    batch = np.stack([long_, short, wavy])
    together = travel_time(batch, field, 2.5, t0=500.0, backend=backend).time_s
    alone = [travel_time(p[None], field, 2.5, t0=500.0, backend=backend).time_s[0] for p in batch]
    assert np.array_equal(together, np.array(alone))
    other = travel_time(batch, field, 2.5, t0=500.0, backend="compiled" if backend == "numpy" else "numpy").time_s
    np.testing.assert_allclose(together, other, rtol=1e-9)
