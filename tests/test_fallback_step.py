"""A fallback step flown from the vehicle's heading is within the yaw-rate
limit in the shared verdict however short the run flown since the last corner
(mc-75010 and mc-75019 on main bb57a08: a step away begun 0.65 m and 0.07 m
into the piece the vehicle was on turned at once, 2.5 and 16 times the limit
in the truth)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mission.leg import escape_track
from models.ocean import UniformCurrent
from models.survey_turns import turn_radius
from models.vehicle import VehicleLimits
from planners.base import PathProblem
from planners.path.evaluation import path_result

V = VehicleLimits()
BOUNDS = ((0.0, 10000.0), (0.0, 10000.0), (0.0, 100.0))


@pytest.mark.parametrize("run_m", [0.1, 0.6, 50.0])
@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 180.0, 250.0])
def test_a_step_away_turns_within_the_limit_after_any_run(run_m, direction_deg):
    heading = np.array([-1.019, 3.415])  # north-north-west, as in mc-75010
    velocity = np.r_[heading, 0.0]
    R = turn_radius(V.speed, V.max_yaw_rate, 0.5)
    S = escape_track([7901.7, 4153.2, 86.7], heading, math.radians(direction_deg), 190.0, R, 10.0, BOUNDS)
    problem = PathProblem(start=S[0], goal=S[-1], current=UniformCurrent(0.3, -0.4), vehicle=V, bounds=BOUNDS,
                          start_velocity=velocity, start_run_m=run_m)
    res = path_result(problem, S)
    assert res.violations["yaw_rate"] == 0.0, res.violations
