"""The shared path evaluation: every violation term fires when it should, and only then."""
import math

import numpy as np
import pytest

from models.obstacles import Obstacles
from models.ocean import UniformCurrent
from models.spline import resample_polyline, straight_control_points
from models.vehicle import VehicleLimits
from planners.base import PathProblem
from planners.path.evaluation import (
    DEFAULT_PENALTY_S_PER_M,
    evaluate_paths,
    path_result,
)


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


# --------------------------------------------------------------------------- one verdict, whatever the sampling

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from shapely.geometry import Point, Polygon  # noqa: E402

from models.ocean import LambVortexField  # noqa: E402
from models.terrain import Terrain  # noqa: E402


def densify(P, n_total):
    """The same polyline with points inserted evenly on its pieces (its vertices kept)."""
    P = np.asarray(P, float)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    extra = n_total - len(P)
    share = np.floor(extra * seg / max(seg.sum(), 1e-9)).astype(int)
    out = [P[:1]]
    for a, b, k in zip(P[:-1], P[1:], share):
        f = (np.arange(1, k + 2) / (k + 1))[:, None]
        out.append(a + f * (b - a))
    return np.vstack(out)


def random_world(seed):
    rng = np.random.default_rng(seed)
    field = LambVortexField.random(rng, (0, 4000), (-1500, 1500), n_vortices=(2, 4), radius_range=(300, 900),
                                   max_speed=1.2)
    island = Point(rng.uniform(1200, 2800), rng.uniform(-900, 900)).buffer(rng.uniform(100, 300))
    terrain = Terrain.from_polygons([island], (-500, 4500), (-1500, 1500), resolution_m=25)
    obs = Obstacles([[rng.uniform(500, 3500), rng.uniform(-800, 800), 10.0]], [rng.uniform(30, 80)], [5.0],
                    [bool(rng.integers(2))], drift=UniformCurrent(rng.normal(0, 0.3), rng.normal(0, 0.3)))
    return PathProblem(start=[0, 0, 10], goal=[4000, 0, 10], current=field, terrain=terrain, obstacles=obs,
                       bounds=((-500, 4500), (-1500, 1500), (0, 100)))


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_vertices=st.integers(2, 7))
def test_the_verdict_and_the_time_do_not_depend_on_the_sampling(seed, n_vertices):
    p = random_world(seed)
    rng = np.random.default_rng(seed + 1)
    inner = np.column_stack([np.sort(rng.uniform(300, 3700, n_vertices - 2)), rng.uniform(-1200, 1200,
                                                                                          n_vertices - 2),
                             np.full(n_vertices - 2, 10.0)])
    P = np.vstack([p.start, inner, p.goal])
    coarse = path_result(p, P)
    for n in (50, 1000):
        fine = path_result(p, densify(P, n))
        assert fine.valid == coarse.valid
        assert fine.travel_time_s == pytest.approx(coarse.travel_time_s, rel=1e-3)
        for term in ("collision", "current", "yaw_rate"):
            assert (fine.violations[term] > 0) == (coarse.violations[term] > 0), term


def test_a_thin_land_spit_between_two_samples_is_caught():
    spit = Polygon([(1495, -400), (1505, -400), (1505, 400), (1495, 400)])  # 10 m wide, thinner than a cell
    terrain = Terrain.from_polygons([spit], (-500, 3500), (-1000, 1000), resolution_m=25)
    # the raster misses the spit entirely (no cell centre lies on it); the exact geometry has it
    assert not terrain.forbidden_grid.any() and terrain.is_land(np.array([[1500.0, 0.0]]))[0]
    p = problem(terrain=terrain, clearance_m=0.0)
    for n in (2, 7, 200):  # no sample on the spit
        line = straight_control_points(p.start, p.goal, n)
        line[:, 0] += 0.37  # keep samples off x = 1500 exactly
        line[0], line[-1] = p.start, p.goal
        r = path_result(p, line)
        assert not r.valid and r.violations["collision"] > 0, n


def test_a_two_point_line_across_a_headland_is_invalid():
    headland = Polygon([(1000, -2000), (2000, -2000), (1600, 50), (1400, 50)])  # its tip just reaches y = 50
    terrain = Terrain.from_polygons([headland], (-500, 3500), (-1000, 1000), resolution_m=25)
    p = problem(terrain=terrain)
    r = path_result(p, np.array([p.start, p.goal]))
    assert not r.valid and r.violations["collision"] > 0
    detour = np.array([p.start, [1500, 300, 10.0], p.goal])
    assert path_result(p, detour).violations["collision"] == 0


def test_clearances_are_reported_exactly():
    obs = Obstacles([[1500.0, 200, 10]], [50.0], [5.0], [False])
    island = Point(2500, -300).buffer(100)
    terrain = Terrain.from_polygons([island], (-500, 3500), (-1000, 1000), resolution_m=25)
    p = problem(obstacles=obs, terrain=terrain, k_sigma=2.0)
    line = np.array([p.start, p.goal])
    e = evaluate_paths(p, line[None], exact=True)
    assert e.obstacle_clearance_m[0, 0] == pytest.approx(200 - 50 - 2 * 5, abs=1e-6)
    assert e.land_clearance_m[0] == pytest.approx(200.0, abs=0.5)  # the buffer is a 64-gon
