"""The OMPL sampling planners with the travel-time objective.

Known answers (Zermelo, uniform current), safety against obstacle spheres and
land polygons checked independently of the shared evaluation, determinism for
a seed, the time budget, hard instances, refused/unknown planner names, the
plain-Python copy of the travel-time law, and a clean interpreter exit.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.caps import within_cap

pytest.importorskip("ompl")

from test_path_reference import coast_problem, land_clearance, obstacle_clearance  # noqa: E402

from comparisons.cases import (  # noqa: E402
    ZERMELO_OPTIMUM_S,
    uniform_problem,
    vortex_problem,
    zermelo_problem,
)
from models.obstacles import Obstacles  # noqa: E402
from models.ocean import UniformCurrent  # noqa: E402
from models.vehicle import (  # noqa: E402
    MIN_GROUND_SPEED_FRACTION,
    ground_speed,
    straight_uniform_time,
)
from planners.base import PathProblem, Status, Termination  # noqa: E402
from planners.path.ompl_sampling import (  # noqa: E402
    REFUSED_PLANNERS,
    SUPPORTED_PLANNERS,
    OMPLPlanner,
    _scalar_ground_speed,
)
from planners.registry import SpecError, make  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_scalar_law_is_the_shared_law():
    rng = np.random.default_rng(0)
    ang = rng.uniform(0, 2 * np.pi, 5000)
    tan = np.column_stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)])
    cur = np.column_stack([rng.uniform(-3.5, 3.5, (5000, 2)), np.zeros(5000)])
    g, ok, _ = ground_speed(tan, cur, 2.5)
    g_min = MIN_GROUND_SPEED_FRACTION * 2.5
    for k in range(5000):
        s = _scalar_ground_speed(tan[k, 0], tan[k, 1], cur[k, 0], cur[k, 1], 2.5, g_min)
        assert (s is not None) == bool(ok[k])
        if s is not None:
            assert s == pytest.approx(g[k], rel=1e-12, abs=1e-12)


def test_zermelo_within_half_percent():
    res = make("path", "ompl").plan(zermelo_problem(), Termination(wall_s=5), seed=1)
    assert res.valid and res.status == Status.VALID
    assert abs(res.travel_time_s - ZERMELO_OPTIMUM_S) / ZERMELO_OPTIMUM_S < 0.005
    assert res.travel_time_s < 1200.0 - 6.0  # clearly below the straight line (1200 s)


def test_uniform_current_within_half_percent():
    prob = uniform_problem()
    exact = straight_uniform_time(prob.goal - prob.start, [0.8, -0.5, 0.0], 2.5)
    res = make("path", "ompl").plan(prob, Termination(wall_s=3), seed=1)
    assert res.valid
    assert abs(res.travel_time_s - exact) / exact < 0.005


def test_uniform_current_with_the_numpy_law_cost_model():
    prob = uniform_problem()
    exact = straight_uniform_time(prob.goal - prob.start, [0.8, -0.5, 0.0], 2.5)
    # a fixed number of iterations, not a time budget: the slow numpy law gets some 10x fewer motions in
    # a given time, so a timed run's quality depends on the machine's load (it failed CI on a busy host)
    spec = "ompl:cost=law,iterations=600,simplify_rounds=10"
    res = make("path", spec).plan(prob, Termination(wall_s=60), seed=1)
    again = make("path", spec).plan(prob, Termination(wall_s=60), seed=1)
    assert res.valid and res.info["cost_model"] == "law"
    assert again.travel_time_s == res.travel_time_s  # deterministic for a seed
    assert abs(res.travel_time_s - exact) / exact < 0.005


@pytest.mark.parametrize("planner", ["RRTstar", "BITstar"])
def test_vortex_obstacles_zero_collisions(planner):
    prob = vortex_problem(4)
    res = make("path", f"ompl:planner={planner}").plan(prob, Termination(wall_s=3), seed=2)
    assert res.valid and res.violation == 0.0, res.message
    assert obstacle_clearance(res.samples, prob.obstacles, prob.k_sigma) >= prob.clearance_m - 1e-6
    assert np.allclose(res.samples[0], prob.start) and np.allclose(res.samples[-1], prob.goal)


def test_coast_zero_collisions():
    prob, land = coast_problem()
    res = make("path", "ompl").plan(prob, Termination(wall_s=3), seed=3)
    assert res.valid, res.message
    assert land_clearance(res.samples, land) >= prob.clearance_m - 10.0  # raster: about one 10 m cell
    assert land_clearance(res.samples, land) > 0


def test_deterministic_for_a_seed_with_iteration_termination():
    prob = vortex_problem(6)
    spec = "ompl:iterations=1500,simplify_rounds=30"
    a = make("path", spec).plan(prob, Termination(wall_s=20), seed=11)
    b = make("path", spec).plan(prob, Termination(wall_s=20), seed=11)
    assert a.info["iterations"] == 1500 == b.info["iterations"] and a.info["simplify_rounds"] == 30
    assert np.array_equal(a.samples, b.samples)
    c = make("path", spec).plan(prob, Termination(wall_s=20), seed=12)
    assert not np.array_equal(a.samples, c.samples)


@pytest.mark.capped
def test_time_budget_is_respected():
    res = make("path", "ompl:planner=SORRTstar").plan(vortex_problem(1), Termination(wall_s=2.0), seed=0)
    assert within_cap(res, 2.0)  # the shared generous cap rule (tests/caps.py)
    assert res.samples is not None


def _ring(goal, n=16, ring_r=200.0, r=60.0):
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c = np.column_stack([goal[0] + ring_r * np.cos(ang), goal[1] + ring_r * np.sin(ang), np.full(n, goal[2])])
    return Obstacles(c, np.full(n, r), np.full(n, 2.0), np.zeros(n, bool))


def test_goal_enclosed_by_obstacles_returns_a_status():
    base = zermelo_problem()
    prob = PathProblem(start=base.start, goal=base.goal, current=base.current, obstacles=_ring(base.goal),
                       bounds=base.bounds)
    res = make("path", "ompl").plan(prob, Termination(wall_s=1.5), seed=0)
    assert res.status in (Status.VIOLATING, Status.TIMEOUT, Status.INFEASIBLE)
    assert not res.valid


def test_current_stronger_than_the_vehicle_returns_a_status():
    prob = PathProblem(start=[0, 0, 10], goal=[3000, 0, 10], current=UniformCurrent(-3.0, 0.0),
                       bounds=((-500, 3500), (-1000, 1000), (0, 100)))
    res = make("path", "ompl").plan(prob, Termination(wall_s=1.5), seed=0)
    assert res.status in (Status.VIOLATING, Status.TIMEOUT, Status.INFEASIBLE, Status.VALID)
    assert not res.valid  # no path can beat that current
    assert math.isfinite(res.travel_time_s)


def test_unknown_and_refused_planner_names_fail_clearly():
    with pytest.raises(SpecError, match="unknown OMPL planner 'NoSuch'.*RRTstar"):
        make("path", "ompl:planner=NoSuch")
    for name in ("PRMstar", "AORRTC", "SST"):
        with pytest.raises(SpecError, match=f"'{name}' is refused"):
            make("path", f"ompl:planner={name}")
        res = OMPLPlanner(planner=name).plan(uniform_problem(), Termination(wall_s=5), seed=0)  # no work in __init__
        assert res.status == Status.INVALID_INPUT and "refused" in res.message
        assert name in OMPLPlanner.notes
    assert set(REFUSED_PLANNERS).isdisjoint(SUPPORTED_PLANNERS)
    with pytest.raises(SpecError):
        make("path", "ompl:cost=magic")


def test_interpreter_exit_is_clean():
    """No nanobind leak report (and no OMPL log) on stderr after planning."""
    code = ("from comparisons.cases import zermelo_problem\n"
            "from planners.base import Termination\n"
            "from planners.registry import make\n"
            "r = make('path', 'ompl:planner=BITstar').plan(zermelo_problem(), Termination(wall_s=0.5), seed=0)\n"
            "print(r.status)\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60,
                         env={**os.environ, "PYTHONPATH": REPO})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() in ("valid", "violating", "timeout")
    assert out.stderr == ""
