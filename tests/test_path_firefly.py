"""Tests of the firefly path planner (the paper's LOP-P, section 3.2) and of the
shared B-spline planner helpers. Independent checks (clearance from obstacle
spheres and land, pitch, yaw rate) live here and are reused by
test_path_casadi.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

from comparisons.cases import (
    ZERMELO_OPTIMUM_S,
    uniform_problem,
    vortex_problem,
    zermelo_problem,
)
from models.obstacles import Obstacles
from models.ocean import LambVortexField, UniformCurrent
from models.vehicle import VehicleLimits, straight_uniform_time
from planners.base import PathProblem, PathResult, Status, Termination
from planners.path.candidates import path_family, search_box
from planners.path.firefly import FireflyPlanner
from planners.path.warm_start import fit_control_points, warm_start_candidate
from planners.registry import make
from tests.caps import within_cap

try:  # the real coast model, when it is there
    from models.terrain import Terrain
except ImportError:  # pragma: no cover
    Terrain = None


# =========================================================================== shared fixtures and checks


class IslandTerrain:
    """A stand-in for models.terrain.Terrain: one round island (centre, radius in m)."""

    has_land = True

    def __init__(self, cx: float, cy: float, radius: float):
        self.cx, self.cy, self.radius = float(cx), float(cy), float(radius)

    def signed_distance(self, xy):
        xy = np.asarray(xy, float)
        return np.hypot(xy[..., 0] - self.cx, xy[..., 1] - self.cy) - self.radius

    def is_land(self, xy):
        return self.signed_distance(xy) < 0.0

    def casadi_signed_distance(self):
        import casadi as ca

        x, y = ca.MX.sym("x"), ca.MX.sym("y")
        return ca.Function("sd", [x, y], [ca.sqrt((x - self.cx) ** 2 + (y - self.cy) ** 2 + 1e-9) - self.radius])


def obstacle_problem(terrain=None, current=None, vehicle=None, goal=(3000.0, 0.0, 10.0)) -> PathProblem:
    """A 3 km leg with three static uncertain obstacles (one on the straight line)."""
    obs = Obstacles(
        centres=[[1500.0, 0.0, 10.0], [800.0, -350.0, 10.0], [2300.0, 300.0, 10.0]],
        radius=[150.0, 90.0, 110.0], sigma=[15.0, 9.0, 11.0], moving=[False, False, False],
    )
    return PathProblem(
        start=[0.0, 0.0, 10.0], goal=list(goal),
        current=current if current is not None else UniformCurrent(0.4, 0.3),
        vehicle=vehicle if vehicle is not None else VehicleLimits(),
        terrain=terrain, obstacles=obs,
        bounds=((-500.0, 3500.0), (-1500.0, 1500.0), (0.0, 100.0)), name="obstacles",
    )


ISLAND = IslandTerrain(1500.0, 420.0, 200.0)


def island_problem(terrain=ISLAND) -> PathProblem:
    """The obstacle leg with land north of the line: the path must squeeze
    between it and the obstacles or go round."""
    return obstacle_problem(terrain=terrain)


def real_terrain_problem():
    """The obstacle leg with a real Terrain raster (models.terrain) of the same island."""
    if Terrain is None:
        pytest.skip("models.terrain not available")
    from shapely.geometry import Point

    ter = Terrain.from_polygons([Point(ISLAND.cx, ISLAND.cy).buffer(ISLAND.radius)],
                                (-500.0, 3500.0), (-1500.0, 1500.0), resolution_m=20.0)
    return obstacle_problem(terrain=ter)


def min_obstacle_clearance(problem: PathProblem, samples: np.ndarray, times: np.ndarray) -> float:
    """Smallest margin (m) of the samples outside every obstacle's sphere of
    radius + k_sigma sigma + clearance_m (negative: inside)."""
    obs = problem.obstacles
    st = obs.at(np.asarray(times))
    d = np.linalg.norm(samples[:, None, :] - np.asarray(st.centres), axis=-1)
    need = obs.radius + problem.k_sigma * np.asarray(st.sigma) + problem.clearance_m
    return float((d - need).min())


def min_land_clearance(problem: PathProblem, samples: np.ndarray) -> float:
    """Smallest margin (m) of the samples beyond land + clearance_m, computed
    from the island's geometry (not from the planner's terrain object)."""
    r = np.hypot(samples[:, 0] - ISLAND.cx, samples[:, 1] - ISLAND.cy) - ISLAND.radius
    return float((r - problem.clearance_m).min())


def max_abs_pitch(samples: np.ndarray) -> float:
    """Largest |pitch| (rad) of the pieces of a polyline."""
    d = np.diff(samples, axis=0)
    return float(np.max(np.abs(np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])))))


def max_abs_yaw_rate(samples: np.ndarray, times: np.ndarray) -> float:
    """Largest |yaw rate| (rad/s): the turn between consecutive pieces over the
    time between their midpoints."""
    d = np.diff(samples, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(yaw) + math.pi) % (2 * math.pi) - math.pi)
    dt = np.diff(times)
    return float(np.max(turn / (0.5 * (dt[1:] + dt[:-1]))))


def assert_collision_free(problem: PathProblem, res: PathResult, land: bool = False):
    assert res.valid, res.message
    assert res.violations["collision"] == 0.0
    assert min_obstacle_clearance(problem, res.samples, res.sample_times) >= -1e-6
    if land:
        # the raster terrain is accurate to about a cell (20 m); the stand-in is exact
        tol = 0.0 if isinstance(problem.terrain, IslandTerrain) else 25.0
        assert min_land_clearance(problem, res.samples) >= -tol


def straight_time(problem: PathProblem) -> float:
    return make("path", "straight").plan(problem, Termination(wall_s=5), seed=0).travel_time_s


# =========================================================================== helpers (candidates.py, warm_start.py)


def test_fit_control_points_reproduces_a_spline():
    from models.spline import sample_spline

    C = np.array([[0, 0, 10], [700, 600, 20], [1500, -300, 30], [2300, 500, 20], [3000, 0, 10]], float)
    C2 = fit_control_points(sample_spline(C, 200), 12)
    assert np.allclose(C2[[0, -1]], C[[0, -1]])
    # a 5-point spline refitted onto 12 points (parameterised by arc length): the same curve
    dense, dense2 = sample_spline(C, 3000), sample_spline(C2, 3000)
    gap = np.linalg.norm(dense2[::10, None] - dense[None], axis=-1).min(axis=1).max()
    assert gap < 5.0  # m, on a curve of +-600 m over 3 km


def test_path_family_is_diverse_and_in_the_box():
    p = vortex_problem(0)
    C = path_family(p, 7, 80, np.random.default_rng(1))
    lo, hi = search_box(p)
    assert C.shape == (80, 7, 3)
    assert (C >= lo - 1e-9).all() and (C <= hi + 1e-9).all()
    assert np.allclose(C[:, 0], p.start) and np.allclose(C[:, -1], p.goal)
    # paths pass through every quarter of the box
    mid = C[:, 3, :2]
    centre = 0.5 * (lo[:2] + hi[:2])
    quadrants = {(bool(a), bool(b)) for a, b in (mid > centre)}
    assert len(quadrants) == 4


# =========================================================================== known answers


@pytest.fixture(scope="module")
def zermelo_result():
    return FireflyPlanner(record_stats=True).plan(zermelo_problem(), Termination(wall_s=20), seed=3)


def test_zermelo_within_half_a_percent(zermelo_result):
    r = zermelo_result
    assert r.status == Status.VALID and r.valid
    assert abs(r.travel_time_s / ZERMELO_OPTIMUM_S - 1) < 5e-3
    assert r.travel_time_s < straight_time(zermelo_problem()) - 10.0  # straight: 1200 s
    assert r.info["iterations_done"] == 100


def test_the_swarm_converges_from_the_papers_random_initialisation():
    """Without the diverse initial pool (eq. 10 uniform control points and the
    straight line only) the firefly moves themselves must close the gap."""
    ff = FireflyPlanner(init_pool=1, uniform_fraction=1.0, via_fraction=0.0)
    r = ff.plan(zermelo_problem(), Termination(wall_s=20), seed=0)
    assert r.history[0] / ZERMELO_OPTIMUM_S - 1 > 5e-3  # nothing good to start from
    assert abs(r.travel_time_s / ZERMELO_OPTIMUM_S - 1) < 1e-3


def test_uniform_current_within_half_a_percent():
    p = uniform_problem()
    ref = straight_uniform_time(p.goal - p.start, [0.8, -0.5, 0.0], 2.5)
    r = FireflyPlanner().plan(p, Termination(wall_s=20), seed=0)
    assert r.valid
    assert abs(r.travel_time_s / ref - 1) < 5e-3


def test_history_and_fig11_statistics(zermelo_result):
    r = zermelo_result
    h = np.asarray(r.history)
    assert len(h) == 101 and np.all(np.diff(h) <= 1e-9)  # best cost per iteration, never worse
    stats = r.info["population_stats"]
    for key in ("yaw_deg", "pitch_deg", "yaw_rate_deg_s", "sway_m_s", "surge_m_s"):
        assert len(stats[key]) == 101 and len(stats[key][0]) == 8  # 7 quantiles + mean per iteration
    # Zermelo's shear u = a y: cross-track current only off the x axis; surge <= V
    assert max(row[6] for row in stats["surge_m_s"]) <= 2.5 + 1e-9


# =========================================================================== obstacles and coast


@pytest.mark.parametrize("make_problem", [obstacle_problem, island_problem, real_terrain_problem],
                         ids=["obstacles", "island-stand-in", "island-terrain"])
def test_no_collision_with_obstacles_or_land(make_problem):
    p = make_problem()
    r = FireflyPlanner().plan(p, Termination(wall_s=20), seed=1)
    assert r.status == Status.VALID
    assert_collision_free(p, r, land=p.terrain is not None)
    assert r.travel_time_s < 3000.0 / 2.5 * 1.3


def test_vortex_leg_beats_the_straight_line_validly():
    p = vortex_problem(4)  # the straight line crosses an obstacle and fights the vortices
    r = FireflyPlanner().plan(p, Termination(wall_s=20), seed=4)
    assert_collision_free(p, r)
    assert r.travel_time_s < 0.8 * straight_time(p)


# =========================================================================== contract


def test_deterministic_per_seed():
    p = obstacle_problem()
    a = FireflyPlanner(iterations=30).plan(p, Termination(wall_s=20), seed=11)
    b = FireflyPlanner(iterations=30).plan(p, Termination(wall_s=20), seed=11)
    c = FireflyPlanner(iterations=30).plan(p, Termination(wall_s=20), seed=12)
    assert np.array_equal(a.samples, b.samples) and a.history == b.history
    assert not np.array_equal(a.samples, c.samples)


@pytest.mark.capped
def test_stops_within_its_time_budget():
    p = vortex_problem(1)
    r = FireflyPlanner(iterations=100000).plan(p, Termination(wall_s=1.5), seed=0)
    assert within_cap(r, 1.5)  # the cap, with a generous factor for a busy machine
    assert r.stopped_by == "wall_clock" and 0 <= r.work_done == r.info["iterations_done"] < 100000  # 0 if set-up took the cap
    assert r.samples is not None and r.status == (Status.VALID if r.valid else Status.TIMEOUT)


def _replan_problem(p: PathProblem, old: PathResult, k: int, current=None) -> PathProblem:
    """The same leg re-planned from old sample k (the vehicle's position), at that time."""
    return PathProblem(start=old.samples[k], goal=p.goal, current=current or p.current, vehicle=p.vehicle,
                       terrain=p.terrain, obstacles=p.obstacles, start_time_s=float(old.sample_times[k]),
                       bounds=p.bounds, k_sigma=p.k_sigma, clearance_m=p.clearance_m)


@pytest.mark.parametrize("seed", [2, 5])
def test_warm_replan_never_worse_than_the_old_remainder(seed):
    p = vortex_problem(seed)
    old = FireflyPlanner(iterations=40).plan(p, Termination(wall_s=20), seed=seed)
    # the forecast changed: the vortices moved a little
    f = p.current
    moved = LambVortexField(f.centres + [60.0, -40.0], f.strengths * 1.1, f.radii)
    for current in (None, moved):
        p2 = _replan_problem(p, old, 70, current)
        warm = warm_start_candidate(p2, old)
        r = FireflyPlanner(iterations=20).plan(p2, Termination(wall_s=20), seed=seed, warm_start=old)
        assert np.allclose(r.samples[0], p2.start) and np.allclose(r.samples[-1], p2.goal)
        assert (not r.valid, r.cost) <= (not warm.valid, warm.cost + 1e-9)
        if warm.valid:
            assert r.valid


def test_warm_start_that_cannot_be_beaten_is_returned():
    p = uniform_problem()
    best = FireflyPlanner().plan(p, Termination(wall_s=20), seed=0)  # the straight line is optimal here
    r = FireflyPlanner(iterations=0).plan(p, Termination(wall_s=20), seed=1, warm_start=best)
    warm = warm_start_candidate(p, best)
    assert r.cost <= warm.cost + 1e-9


def test_registry_and_chain_shares():
    f = make("path", "firefly:fireflies=20,iterations=5")
    assert isinstance(f, FireflyPlanner) and f.fireflies == 20 and f.spec == "firefly:fireflies=20,iterations=5"
    assert 0 < FireflyPlanner.budget_share < 1


# =========================================================================== hard instances


def test_start_boxed_in_by_obstacles_returns_a_status():
    ring = [[300 * math.cos(a), 300 * math.sin(a), 10.0] for a in np.linspace(0, 2 * math.pi, 9)[:-1]]
    obs = Obstacles(centres=ring, radius=150.0, sigma=10.0, moving=False)
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=UniformCurrent(0.2, 0.0),
                    obstacles=obs, bounds=((-1000.0, 3500.0), (-1500.0, 1500.0), (0.0, 100.0)))
    r = FireflyPlanner(iterations=20).plan(p, Termination(wall_s=10), seed=0)
    assert r.status in (Status.VIOLATING, Status.INFEASIBLE)
    assert not r.valid and r.samples is not None and r.violations["collision"] > 0


def test_start_inside_an_obstacle_is_infeasible():
    obs = Obstacles(centres=[[0.0, 0.0, 10.0]], radius=100.0, sigma=10.0, moving=False)
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=UniformCurrent(),
                    obstacles=obs)
    r = FireflyPlanner(iterations=10).plan(p, Termination(wall_s=10), seed=0)
    assert r.status == Status.INFEASIBLE and "start" in r.message


def test_goal_against_a_current_stronger_than_the_vehicle():
    p = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=UniformCurrent(-3.0, 0.0),
                    bounds=((-500.0, 3500.0), (-1500.0, 1500.0), (0.0, 100.0)))
    r = FireflyPlanner(iterations=10).plan(p, Termination(wall_s=10), seed=0)
    assert r.status == Status.VIOLATING and not r.valid
    assert r.violations["current"] > 0 and math.isfinite(r.travel_time_s)


def test_invalid_parameters_are_an_invalid_input_status_not_an_exception():
    r = FireflyPlanner(min_ctrl=9, max_ctrl=5).plan(zermelo_problem(), Termination(wall_s=5), seed=0)
    assert r.status == Status.INVALID_INPUT and "min_ctrl" in r.message


def test_population_statistics_are_off_by_default_and_switched_on_for_the_figures():
    from comparisons.suites.common import record_population_stats
    from planners.registry import make

    p = zermelo_problem()
    plain = FireflyPlanner(iterations=5).plan(p, Termination(wall_s=20), seed=1)
    assert not plain.info.get("population_stats")
    chain = record_population_stats(make("path", "firefly:iterations=5>straight"))
    assert chain.planners[0].record_stats is True
    stats = FireflyPlanner(iterations=5, record_stats=True).plan(p, Termination(wall_s=20), seed=1).info["population_stats"]
    assert len(stats["surge_m_s"]) == 6  # the initial population and 5 iterations
    # recording changes nothing of the search
    again = FireflyPlanner(iterations=5, record_stats=True).plan(p, Termination(wall_s=20), seed=1)
    assert np.array_equal(again.samples, plain.samples)
