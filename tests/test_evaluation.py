"""The shared path evaluation: every violation term fires when it should, and only then."""
import math

import numpy as np
import pytest

from models.obstacles import Obstacles
from models.ocean import UniformCurrent
from models.spline import resample_polyline, straight_control_points
from models.vehicle import VehicleLimits
from planners.base import PathProblem
from planners.path.evaluation import DEFAULT_PENALTY_S_PER_M, evaluate_paths, path_result


def problem(**kw):
    base = dict(start=[0, 0, 10], goal=[3000, 0, 10], current=UniformCurrent(0, 0), vehicle=VehicleLimits(),
                bounds=((-500, 3500), (-1000, 1000), (0, 100)))
    base.update(kw)
    return PathProblem(**base)


def ev(p, pts):
    return evaluate_paths(p, np.asarray(pts, float)[None])


def test_clean_straight_path_has_no_violation():
    p = problem()
    e = ev(p, straight_control_points(p.start, p.goal, 100))
    assert e.violation[0] == 0 and e.time_s[0] == pytest.approx(1200.0)
    assert e.cost[0] == pytest.approx(1200.0)


def test_an_obstacle_between_two_samples_is_caught():
    obs = Obstacles([[1500.0, 0, 10]], [30.0], [0.0], [False])
    p = problem(obstacles=obs)
    e = ev(p, [[0, 0, 10], [3000, 0, 10]])  # no sample anywhere near the obstacle
    assert e.violations["collision"][0] > 0
    r = path_result(p, np.array([[0, 0, 10], [3000, 0, 10.0]]))
    assert not r.valid and r.cost == pytest.approx(r.travel_time_s + DEFAULT_PENALTY_S_PER_M * r.violation)
    clear = ev(p, [[0, 0, 10], [1500, 200, 10], [3000, 0, 10]])
    assert clear.violations["collision"][0] == 0


def test_uncertainty_and_clearance_inflate_obstacles():
    obs = Obstacles([[1500.0, 70, 10]], [50.0], [5.0], [False])  # 50 < 70 < 50 + 3 * 5 + 10
    line = straight_control_points([0, 0, 10], [3000, 0, 10], 200)
    assert ev(problem(obstacles=obs, k_sigma=0.0, clearance_m=0.0), line).violations["collision"][0] == 0
    assert ev(problem(obstacles=obs, k_sigma=3.0, clearance_m=10.0), line).violations["collision"][0] > 0


def test_kinematic_depth_bounds_and_current_terms():
    p = problem()
    corner = resample_polyline(np.array([[0, 0, 10], [1500, 0, 10], [1500, 700, 10.0]]), 200)
    assert ev(p, corner).violations["yaw_rate"][0] > 0  # 90 degrees within ~11 m: far above 10 deg/s
    gentle = resample_polyline(np.array([[0, 0, 10], [1500, 300, 10], [3000, 0, 10.0]]), 200)
    assert ev(p, gentle).violations["yaw_rate"][0] == 0
    dive = [[0, 0, 10], [100, 0, 90], [3000, 0, 10]]
    assert ev(p, dive).violations["pitch"][0] > 0
    deep = straight_control_points([0, 0, 10], [3000, 0, 150], 50)
    assert ev(p, deep).violations["depth"][0] > 0
    wide = [[0, 0, 10], [1500, 2000, 10], [3000, 0, 10]]
    assert ev(p, wide).violations["bounds"][0] > 0
    strong = problem(current=UniformCurrent(0, 3.0))
    e = ev(strong, straight_control_points(strong.start, strong.goal, 20))
    assert e.violations["current"][0] > 0 and np.isfinite(e.time_s[0])


def test_repeated_points_do_not_fake_a_turn():
    p = problem()
    pts = np.vstack([straight_control_points([0, 0, 10], [1500, 0, 10], 50),
                     straight_control_points([1500, 0, 10], [3000, 0, 10], 50)])  # 1500 twice
    e = ev(p, pts)
    assert e.violations["yaw_rate"][0] == 0 and e.violation[0] == 0


def test_moving_obstacle_is_judged_when_the_vehicle_is_there():
    # drifts north at 1 m/s from y = -600: it crosses the line near t = 600 s
    obs = Obstacles([[1500.0, -600, 10]], [40.0], [0.0], [True], drift=UniformCurrent(0, 1.0),
                    uncertainty_rate=0.0)
    line = straight_control_points([0, 0, 10], [3000, 0, 10], 200)
    early = problem(obstacles=obs, current=UniformCurrent(0, 0), k_sigma=0)
    # the vehicle passes x = 1500 at t = 600 s: hit
    assert ev(early, line).violations["collision"][0] > 0
    late = problem(obstacles=obs, start_time_s=2000.0, k_sigma=0)
    assert ev(late, line).violations["collision"][0] == 0
    assert math.isfinite(ev(late, line).cost[0])


def test_a_path_that_stops_short_is_not_valid():
    p = problem()
    short = straight_control_points(p.start, [2900, 0, 10], 100)
    e = ev(p, short)
    assert e.violations["endpoints"][0] == pytest.approx(10.0)
    assert e.violation[0] > 0
