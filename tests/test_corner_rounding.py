"""A point inserted on a path does not change its verdict: not in floating
point (a cut micrometres past a sample) and not repeated (a corner with its
point twice is the same corner).

The truth judges a flown track as the samples it flew, cut where the flight
was handed out stretch by stretch (``mission.world.Flight.until``): a cut
micrometres past a sample is collinear but for rounding, and its heading's
rounding (some 1e-7 rad over a 2-micrometre piece at 9 km from the origin)
made it a corner whose run of 2 micrometres gave the real corner before it a
yaw rate 33 000 times the limit (mc-75024, leg 25 -> 32, on main bb57a08).
The verdict (numpy and compiled) takes a vertex for a corner only when its
turn exceeds its pieces' heading rounding (:func:`planners.path.verdict.corner_tolerance`).
A repeated point (a piece without length, as a flight cut exactly at a
sample's time leaves) hid the corner at it: a 90-degree turn on 10-m runs,
18.6 m of yaw violation, was valid with its corner point twice.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from models.ocean import UniformCurrent
from planners.base import PathProblem
from planners.path.evaluation import path_result
from planners.path.verdict import corner_tolerance, track_corners
from tests.test_eval_kernel import compare

#: five samples of the leg flown in mc-75024 (m): a gentle bend, 2-m pieces
BEND = np.array([[5185.693869858444, 9311.019543165661, 30.512674715393747],
                 [5183.945885223186, 9312.2030044175, 30.36192472294279],
                 [5182.1894742517325, 9313.40382955584, 30.207873423160354],
                 [5180.414788008297, 9314.627693935503, 30.050898806128576],
                 [5178.611977557087, 9315.880272911316, 29.89137886192959]])
#: where that flight was cut, 1.9 micrometres past the middle sample (on the piece after it)
CUT = np.array([5182.189472681769, 9313.403830638523, 30.207873284293903])


def bend_problem(**kw) -> PathProblem:
    return PathProblem(start=BEND[0], goal=BEND[-1], current=UniformCurrent(-0.448, -0.169),
                       bounds=((5000.0, 5400.0), (9200.0, 9400.0), (0.0, 100.0)), **kw)


def test_a_cut_micrometres_past_a_sample_is_not_a_corner():
    cut = np.vstack([BEND[:3], CUT, BEND[3:]])
    _, horiz, dpsi, corner = track_corners(cut[None])
    assert 1e-7 < abs(dpsi[0, 2]) < 1e-6  # the cut turns by its rounding, above the old 1e-7 rad threshold
    assert not corner[0, 2]
    assert corner[0, 1]  # the real bend before it stays a corner
    p = bend_problem()
    whole, flown = path_result(p, BEND), path_result(p, cut)
    assert whole.valid and flown.valid
    assert flown.violations["yaw_rate"] == whole.violations["yaw_rate"] == 0.0
    compare(p, cut[None], True)  # the compiled verdict is the definition's


def test_a_path_begun_micrometres_before_a_sample_leaves_along_the_heading():
    # a re-plan from where the vehicle is puts its position in front of the rest (models.polyline.remainder)
    d = BEND[2] - BEND[1]
    rest = np.vstack([BEND[2] - 1e-6 * d, BEND[2:]])  # 2 micrometres before the sample, on the piece flown
    p = replace(bend_problem(start_velocity=[*(2.5 * d[:2] / np.hypot(*d[:2])), 0.0], start_run_m=2.0),
                start=rest[0].copy())
    assert path_result(p, rest).valid
    compare(p, rest[None], True)


def test_the_tolerance_is_the_threshold_on_pieces_of_metres():
    # the rounding of 2-m pieces at 10 km adds 2e-11 rad to the 1e-7 rad threshold: real turns stay corners
    tol = corner_tolerance(np.array([1e4]), np.array([0.0]), np.array([2.0]), np.array([2.0]))
    assert 1e-7 < tol[0] < 1.001e-7


def test_a_corner_with_its_point_repeated_is_the_same_corner():
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[10.0, 10.0, 10.0], current=UniformCurrent(0.3, 0.0),
                    bounds=((-100.0, 100.0), (-100.0, 100.0), (0.0, 100.0)))
    once = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 10.0, 10.0]])
    sharp = path_result(p, once)
    assert not sharp.valid and sharp.violations["yaw_rate"] > 10.0
    for k in (0, 1, 2):  # the start, the corner or the goal repeated
        twice = np.insert(once, k, once[k], axis=0)
        again = path_result(p, twice)
        assert not again.valid
        assert again.violations["yaw_rate"] >= 0.4 * sharp.violations["yaw_rate"]  # (a repeated point weighs less)
        compare(p, twice[None], True)
