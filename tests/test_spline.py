"""B-spline paths and polyline geometry."""
import math

import numpy as np
import pytest

from models.spline import (
    basis_matrix,
    piece_yaw_pitch,
    polyline_length,
    sample_spline,
    spline_curvature,
    straight_control_points,
    yaw_rate,
)


@pytest.mark.parametrize("n_ctrl", [2, 3, 5, 8, 12])
def test_clamped_spline_interpolates_ends_and_partitions_unity(n_ctrl):
    rng = np.random.default_rng(n_ctrl)
    ctrl = rng.uniform(-100, 100, (n_ctrl, 3))
    s = sample_spline(ctrl, 50)
    assert np.allclose(s[0], ctrl[0]) and np.allclose(s[-1], ctrl[-1])
    assert np.allclose(basis_matrix(n_ctrl, 50).sum(axis=1), 1.0)


def test_straight_control_points_give_a_straight_path_of_exact_length():
    ctrl = straight_control_points([0, 0, 10], [3000, 4000, 10], 6)
    s = sample_spline(ctrl, 200)
    assert polyline_length(s) == pytest.approx(5000.0, rel=1e-12)
    yaw, pitch = piece_yaw_pitch(s)
    assert np.allclose(yaw, math.atan2(4000, 3000)) and np.allclose(pitch, 0.0)


def test_population_sampling_is_batched():
    rng = np.random.default_rng(0)
    pop = rng.uniform(0, 100, (80, 7, 3))
    s = sample_spline(pop, 200)
    assert s.shape == (80, 200, 3)
    assert np.allclose(s[13], sample_spline(pop[13], 200))


def test_pitch_sign_climbing_is_positive():
    s = np.array([[0, 0, 50.0], [100, 0, 0.0]])  # depth decreases: climbing
    _, pitch = piece_yaw_pitch(s)
    assert pitch[0] == pytest.approx(math.atan2(50, 100))


def test_yaw_rate_on_a_circle_is_speed_over_radius():
    R, V = 500.0, 2.5
    th = np.linspace(0, math.pi, 721)
    pts = np.column_stack([R * np.cos(th), R * np.sin(th), np.zeros_like(th)])
    piece_t = np.linalg.norm(np.diff(pts, axis=0), axis=1) / V
    assert np.allclose(yaw_rate(pts, piece_t), V / R, rtol=1e-4)


def test_spline_curvature_of_a_straight_line_is_zero_and_sign_of_a_left_turn():
    assert np.allclose(spline_curvature(straight_control_points([0, 0, 0], [100, 0, 0], 5)), 0.0)
    ctrl = np.array([[0, 0, 0], [100, 0, 0], [200, 100, 0], [200, 200, 0.0]])
    assert (spline_curvature(ctrl)[5:-5] > 0).all()


def test_the_design_matrix_is_scipys_bit_for_bit():
    """models.spline.design_matrix replaces scipy.interpolate.BSpline.design_matrix (a short command
    then never imports scipy.interpolate): every basis the planners build, and odd parameters, the same bits."""
    from scipy.interpolate import BSpline

    from models.spline import clamped_knots, design_matrix

    rng = np.random.default_rng(3)
    for n_ctrl in range(2, 20):
        for k in {1, 2, 3, min(3, n_ctrl - 1)}:
            if k > n_ctrl - 1:
                continue
            t = clamped_knots(n_ctrl, k)
            for u in (np.linspace(0.0, 1.0, 7), np.linspace(0.0, 1.0, 200), np.sort(rng.uniform(0, 1, 50)),
                      np.array([0.0, 1.0, 0.5, 1.0 - 1e-16, 1e-300])):
                ours = design_matrix(u, t, k)
                theirs = BSpline.design_matrix(u, t, k).toarray()
                assert ours.shape == theirs.shape and np.array_equal(ours.view(np.int64), theirs.view(np.int64)), \
                    (n_ctrl, k, len(u))  # the bits, signed zeros too
