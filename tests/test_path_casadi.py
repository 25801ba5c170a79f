"""Tests of the casadi/IPOPT path refinement (planners/path/casadi_nlp.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from test_path_firefly import (
    assert_collision_free,
    island_problem,
    max_abs_pitch,
    max_abs_yaw_rate,
    obstacle_problem,
    real_terrain_problem,
    straight_time,
)

from comparisons.cases import (
    ZERMELO_OPTIMUM_S,
    uniform_problem,
    vortex_problem,
    zermelo_problem,
)
from models.obstacles import Obstacles
from models.ocean import LambVortexField, UniformCurrent
from models.vehicle import VehicleLimits, straight_uniform_time
from planners.base import PathProblem, Status, Termination
from planners.path.casadi_nlp import CasadiPlanner, ipopt_status, ipopt_stopped_by
from planners.path.firefly import FireflyPlanner
from planners.path.warm_start import warm_start_candidate
from planners.registry import make
from tests.caps import within_cap

# =========================================================================== known answers


def test_zermelo_within_five_hundredths_of_a_percent():
    r = CasadiPlanner().plan(zermelo_problem(), Termination(wall_s=20), seed=0)
    assert r.status == Status.VALID and r.valid, r.message
    assert abs(r.travel_time_s / ZERMELO_OPTIMUM_S - 1) < 5e-4
    assert r.travel_time_s < straight_time(zermelo_problem()) - 15.0  # straight: 1200 s
    assert r.info["ipopt_status"] == "Solve_Succeeded"


def test_uniform_current_within_half_a_percent():
    p = uniform_problem()
    ref = straight_uniform_time(p.goal - p.start, [0.8, -0.5, 0.0], 2.5)
    r = CasadiPlanner().plan(p, Termination(wall_s=20), seed=0)
    assert r.valid
    assert abs(r.travel_time_s / ref - 1) < 5e-3


# =========================================================================== obstacles, coast, limits


@pytest.fixture(scope="module")
def obstacle_warm():
    """A firefly plan of the obstacle leg (the refinement chain's first stage)."""
    p = obstacle_problem()
    return p, FireflyPlanner(iterations=40).plan(p, Termination(wall_s=20), seed=0)


def test_refines_a_firefly_path_without_collision(obstacle_warm):
    p, ff = obstacle_warm
    r = CasadiPlanner().plan(p, Termination(wall_s=20), seed=0, warm_start=ff)
    assert_collision_free(p, r)
    assert r.cost <= ff.cost + 1e-9
    assert r.info["source"] in ("nlp", "warm_start")


@pytest.mark.parametrize("make_problem", [island_problem, real_terrain_problem],
                         ids=["island-stand-in", "island-terrain"])
def test_no_collision_with_land(make_problem):
    p = make_problem()
    r = CasadiPlanner().plan(p, Termination(wall_s=20), seed=0)
    assert_collision_free(p, r, land=True)
    assert r.info["source"] == "nlp", r.message


def test_respects_yaw_rate_and_pitch_limits():
    # a steep dive (80 m over 600 m: 7.6 deg) under a 5 deg pitch limit, and a slow turner (1.5 deg/s)
    veh = VehicleLimits(max_yaw_rate=math.radians(1.5), max_pitch=math.radians(5.0))
    obs = Obstacles(centres=[[300.0, 0.0, 50.0]], radius=60.0, sigma=5.0, moving=False)
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[600.0, 0.0, 90.0], current=UniformCurrent(0.3, 0.2),
                    vehicle=veh, obstacles=obs, bounds=((-600.0, 1200.0), (-900.0, 900.0), (0.0, 100.0)))
    straight = make("path", "straight").plan(p, Termination(wall_s=5), seed=0)
    assert straight.violations["pitch"] > 0 and straight.violations["collision"] > 0
    r = CasadiPlanner().plan(p, Termination(wall_s=20), seed=0)
    assert r.valid, r.message
    assert max_abs_pitch(r.samples) <= veh.max_pitch + 1e-9
    assert max_abs_yaw_rate(r.samples, r.sample_times) <= veh.max_yaw_rate + 1e-9
    assert np.all(r.samples[:, 2] >= 0.0) and np.all(r.samples[:, 2] <= 100.0)


def test_time_varying_field_uses_a_time_variable_per_sample():
    field = LambVortexField(centres=[[1000.0, 300.0], [2000.0, -400.0]], strengths=[9000.0, -7000.0],
                            radii=[400.0, 350.0], evolve=True, update_rate=6.0, centre_step_m=150.0, seed=4)
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=field, start_time_s=300.0,
                    bounds=((-500.0, 3500.0), (-1500.0, 1500.0), (0.0, 100.0)))
    r = CasadiPlanner().plan(p, Termination(wall_s=20), seed=0)
    assert r.valid and r.info["time_model"] == "one time variable per sample"
    assert r.info["source"] == "nlp", r.message
    assert r.travel_time_s < straight_time(p)
    assert r.sample_times[0] == pytest.approx(300.0)


# =========================================================================== contract


def test_deterministic_per_seed(obstacle_warm):
    p, ff = obstacle_warm
    a = CasadiPlanner().plan(p, Termination(wall_s=20), seed=5, warm_start=ff)
    b = CasadiPlanner().plan(p, Termination(wall_s=20), seed=5, warm_start=ff)
    assert np.array_equal(a.samples, b.samples)


@pytest.mark.capped
def test_stops_within_its_time_budget():
    p = vortex_problem(2)
    for budget in (0.3, 1.2):  # too short to build the NLP; long enough to start IPOPT
        r = CasadiPlanner(tol=1e-14, max_iter=100000).plan(p, Termination(wall_s=budget), seed=0)
        assert within_cap(r, budget)  # the cap, set-up included
        assert r.stopped_by == ("wall_clock" if budget < 1 else r.stopped_by)
        assert r.stopped_by in ("wall_clock", "converged")
    assert r.status == (Status.VALID if r.valid else Status.TIMEOUT) and r.samples is not None


def test_iteration_limit_is_the_work_budget_and_keeps_the_warm_start(obstacle_warm):
    p, ff = obstacle_warm
    r = CasadiPlanner(max_iter=1).plan(p, Termination(wall_s=20), seed=0, warm_start=ff)
    assert r.info["ipopt_status"] == "Maximum_Iterations_Exceeded"
    warm = warm_start_candidate(p, ff)
    assert r.valid and r.cost <= warm.cost + 1e-9 and r.status == Status.VALID
    assert r.stopped_by == "work_budget" and r.work_done == 1 and r.work_unit == "IPOPT iterations"
    if r.info["source"] == "warm_start":
        assert "warm start" in r.message


def test_ipopt_status_mapping():
    assert ipopt_status("Solve_Succeeded", True) == Status.VALID
    assert ipopt_status("Solved_To_Acceptable_Level", True) == Status.VALID
    assert ipopt_status("Solve_Succeeded", False) == Status.VIOLATING
    assert ipopt_status("Maximum_Iterations_Exceeded", True) == Status.VALID
    assert ipopt_status("Maximum_Iterations_Exceeded", False) == Status.VIOLATING
    assert ipopt_status("Maximum_CpuTime_Exceeded", False) == Status.TIMEOUT
    assert ipopt_status("Maximum_WallTime_Exceeded", True) == Status.VALID
    assert ipopt_stopped_by("Maximum_WallTime_Exceeded") == "wall_clock"
    assert ipopt_stopped_by("Maximum_Iterations_Exceeded") == "work_budget"
    assert ipopt_stopped_by("Solve_Succeeded") == "converged"
    assert ipopt_status("Infeasible_Problem_Detected", False) == Status.INFEASIBLE
    assert ipopt_status("Restoration_Failed", False) == Status.VIOLATING


def test_warm_replan_from_part_way_never_worse_than_the_old_remainder():
    p = vortex_problem(7)
    old = FireflyPlanner(iterations=30).plan(p, Termination(wall_s=20), seed=7)
    f = p.current
    moved = LambVortexField(f.centres + [80.0, 50.0], f.strengths * 0.9, f.radii)
    for k, current in ((60, None), (100, moved)):
        p2 = PathProblem(start=old.samples[k], goal=p.goal, current=current or p.current, vehicle=p.vehicle,
                         obstacles=p.obstacles, start_time_s=float(old.sample_times[k]), bounds=p.bounds)
        warm = warm_start_candidate(p2, old)
        r = CasadiPlanner().plan(p2, Termination(wall_s=20), seed=0, warm_start=old)
        assert np.allclose(r.samples[0], p2.start) and np.allclose(r.samples[-1], p2.goal)
        assert (not r.valid, r.cost) <= (not warm.valid, warm.cost + 1e-9)


def test_chain_refines_firefly():
    p = vortex_problem(4)
    chain = make("path", "firefly>casadi")
    r = chain.plan(p, Termination(wall_s=20), seed=4)
    stages = r.info["stages"]
    assert [s["planner"] for s in stages] == ["firefly", "casadi"]
    assert r.valid and r.cost <= stages[0]["cost"] + 1e-9
    assert 0 < CasadiPlanner.budget_share < 1


#: the reference planner's travel time (s) on vortex_problem(7107, n_obstacles=(2, 2)), a two-obstacle
#: vortex leg no suite uses: ``make("path", "reference").plan(p, seed=0).travel_time_s`` (lattice, polish
#: and casadi:n_nlp=100,obj_scale=1, 20 s of CPU: too long for the suite)
REFERENCE_7107_S = 808.8840473124163


def test_chain_reaches_the_reference_on_a_small_work_budget():
    # a weak firefly (20 iterations, 0.23 % slower than the reference) and 15 IPOPT iterations: the NLP,
    # its objective scaled against its barrier terms, reaches the reference's corridor optimum within 0.2 %
    # (IPOPT's objective unscaled wandered off its warm start and returned it: +0.234 %)
    p = vortex_problem(7107, n_obstacles=(2, 2))
    r = make("path", "firefly:iterations=20>casadi:max_iter=15").plan(p, Termination(wall_s=60), seed=0)
    stages = r.info["stages"]
    assert r.valid and r.info["source"] == "nlp", r.message
    assert stages[0]["cost"] > 1.002 * REFERENCE_7107_S  # (firefly alone does not)
    assert r.travel_time_s <= 1.002 * REFERENCE_7107_S
    assert r.info["ipopt_iterations"] <= 15


# =========================================================================== hard instances


def test_start_boxed_in_by_obstacles_returns_a_status():
    ring = [[300 * math.cos(a), 300 * math.sin(a), 10.0] for a in np.linspace(0, 2 * math.pi, 9)[:-1]]
    obs = Obstacles(centres=ring, radius=150.0, sigma=10.0, moving=False)
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=UniformCurrent(0.2, 0.0),
                    obstacles=obs, bounds=((-1000.0, 3500.0), (-1500.0, 1500.0), (0.0, 100.0)))
    r = CasadiPlanner().plan(p, Termination(wall_s=10), seed=0)
    assert r.status in (Status.VIOLATING, Status.INFEASIBLE, Status.TIMEOUT)
    assert not r.valid and r.samples is not None


@pytest.mark.capped
def test_goal_against_a_current_stronger_than_the_vehicle():
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=UniformCurrent(-3.0, 0.0),
                    bounds=((-500.0, 3500.0), (-1500.0, 1500.0), (0.0, 100.0)))
    r = CasadiPlanner().plan(p, Termination(wall_s=2), seed=0)
    assert r.status in (Status.VIOLATING, Status.INFEASIBLE, Status.TIMEOUT)
    assert not r.valid and r.samples is not None and math.isfinite(r.cost)
    assert within_cap(r, 2.0)  # the shared generous cap rule (tests/caps.py)


@pytest.mark.parametrize("cap_s", [10.0, 0.01])  # 0.01 s: no time to build the NLP (as on a very busy machine)
def test_start_inside_an_obstacle_is_infeasible(cap_s):
    obs = Obstacles(centres=[[0.0, 0.0, 10.0]], radius=100.0, sigma=10.0, moving=False)
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=UniformCurrent(), obstacles=obs)
    r = CasadiPlanner().plan(p, Termination(wall_s=cap_s), seed=0)
    assert r.status == Status.INFEASIBLE and "start" in r.message


def test_the_nlp_is_built_once_per_structure_and_reused_with_new_parameters():
    from comparisons.cases import vortex_problem
    from models.ocean import FrozenField
    from planners.path import casadi_nlp

    base = vortex_problem(1, evolve=True)

    def leg(t):
        return PathProblem(start=base.start, goal=base.goal, current=FrozenField(base.current, t),
                           obstacles=base.obstacles, bounds=base.bounds)

    casadi_nlp._SOLVERS.clear()
    first = CasadiPlanner(warm_multipliers=False).plan(leg(0.0), seed=0)
    built = len(casadi_nlp._SOLVERS)
    again = CasadiPlanner(warm_multipliers=False).plan(leg(0.0), seed=0)
    assert len(casadi_nlp._SOLVERS) == built  # the same structure: the cached solver
    np.testing.assert_array_equal(again.samples, first.samples)
    casadi_nlp._SOLVERS.clear()
    fresh = CasadiPlanner(warm_multipliers=False).plan(leg(0.0), seed=0)
    np.testing.assert_array_equal(fresh.samples, first.samples)  # cached or built anew: one answer
    # a later snapshot of the same current: the vortex numbers are parameters, so the structure holds
    # and a re-plan of the same leg starts from the last solve's multipliers
    planner = CasadiPlanner()
    planner.plan(leg(0.0), seed=0, warm_start=first)
    replan = planner.plan(leg(300.0), seed=0, warm_start=first)
    assert replan.valid and replan.info["warm_multipliers"]
    assert not CasadiPlanner(warm_multipliers=False).plan(leg(300.0), seed=0, warm_start=first).info[
        "warm_multipliers"]
