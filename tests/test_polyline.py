"""Where the vehicle is on a path and the rest of the path (models/polyline.py)."""
from __future__ import annotations

import numpy as np
import pytest

from models.polyline import (
    approach,
    project_onto_pieces,
    remainder,
    resample_by_arc_length,
    resampled_remainder,
)


def line(n=11, length=1000.0):
    return np.column_stack([np.linspace(0, length, n), np.zeros(n), np.full(n, 5.0)])


def test_projection_finds_the_foot_on_every_piece():
    S = np.array([[0.0, 0, 0], [100, 0, 0], [100, 100, 0]])
    t, foot, dd = project_onto_pieces(S, [60.0, 20.0, 0.0])
    assert t == pytest.approx([0.6, 0.2]) and np.allclose(foot, [[60, 0, 0], [100, 20, 0]]) and dd == pytest.approx([1e4, 1e4])


def test_remainder_starts_at_the_vehicle():
    s = line()
    r = remainder(s, [430.0, 5.0, 5.0])
    assert np.allclose(r[0], [430, 5, 5]) and r[1, 0] == 500.0 and np.allclose(r[-1], s[-1])
    assert np.array_equal(remainder(s, s[-1]), np.vstack([s[-1], s[-1]]))  # at the end: still two points


def test_approach_is_the_planned_velocity_and_run_on_the_piece_flown():
    S = line(11)
    T = np.linspace(0.0, 400.0, 11)  # 100 m per 40 s: 2.5 m/s
    v, run, piece = approach(S, T, [430.0, 1.0, 5.0])
    assert piece == 4 and run == pytest.approx(30.0) and v == pytest.approx([2.5, 0.0, 0.0])
    v, run, piece = approach(S, T, S[3])  # at a sample the piece that ends there counts
    assert piece == 2 and run == pytest.approx(100.0)
    twice = np.insert(S, 4, S[4], axis=0)  # a repeated point has no heading: it is never the piece
    assert approach(twice, np.insert(T, 4, T[4]), S[4])[2] == 3


def test_resampled_remainder_starts_at_the_vehicle_and_ends_at_the_goal():
    old = np.column_stack([np.linspace(0, 3000, 50), 400 * np.sin(np.linspace(0, np.pi, 50)), np.full(50, 10.0)])
    pos = old[20] + [5.0, -3.0, 0.0]
    rem = resampled_remainder(old, pos, old[-1], 200)
    assert rem.shape == (200, 3) and np.allclose(rem[0], pos) and np.array_equal(rem[-1], old[-1])
    # it follows the old path (every remainder point is close to the old polyline)
    assert np.linalg.norm(rem[:, None, :2] - old[None, :, :2], axis=-1).min(axis=1).max() < 40.0
    goal = np.array([3200.0, 100.0, 10.0])  # a new goal: the rest is led on to it
    assert np.array_equal(resampled_remainder(old, pos, goal, 200)[-1], goal)
    for bad in (None, old[:1], old[:, :2], np.vstack([old, [np.nan, 0, 0]])):
        assert resampled_remainder(bad, pos, goal, 200) is None


def test_resampling_skips_pieces_of_length_zero():
    P = np.array([[0.0, 0, 0], [0, 0, 0], [10, 0, 0]])
    assert np.allclose(resample_by_arc_length(P, 3), [[0, 0, 0], [5, 0, 0], [10, 0, 0]])
    assert np.array_equal(resample_by_arc_length(P[:2], 4), np.zeros((4, 3)))
