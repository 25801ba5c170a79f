"""The near-exact reference path planner (lattice Dijkstra + polish) and its lattice machinery.

Known answers: Zermelo's shear flow (analytic minimum time) and a uniform
current (closed form, straight line optimal). Safety is checked against the
obstacle spheres and land polygons independently of the shared evaluation.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from comparisons.cases import (
    ZERMELO_OPTIMUM_S,
    uniform_problem,
    vortex_problem,
    zermelo_problem,
)
from models.obstacles import Obstacles
from models.ocean import UniformCurrent
from models.terrain import Terrain
from models.vehicle import VehicleLimits, straight_uniform_time
from planners.base import PathProblem, Status, Termination
from planners.path.evaluation import evaluate_paths
from planners.path.lattice import (
    FreeSpace,
    angular_bound,
    edge_times,
    fillet_polyline,
    lattice_shortest_path,
    stencil,
    to_3d,
)
from planners.path.reference import ReferencePlanner
from planners.registry import SpecError, make
from tests.caps import within_cap

FAST = "reference:check=false,refine=false"


# --------------------------------------------------------------------------- independent checks


def densify(samples: np.ndarray, step_m: float = 1.0) -> np.ndarray:
    out = [samples[:1]]
    for a, b in zip(samples[:-1], samples[1:]):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step_m)))
        out.append(a + (np.arange(1, n + 1) / n)[:, None] * (b - a))
    return np.concatenate(out)


def obstacle_clearance(samples: np.ndarray, obstacles: Obstacles, k_sigma: float) -> float:
    """Smallest distance (m) of the densified track outside any inflated sphere."""
    P = densify(samples)
    d = np.linalg.norm(P[:, None, :] - obstacles.centres[None], axis=-1) - (obstacles.radius + k_sigma * obstacles.sigma)
    return float(d.min())


def land_clearance(samples: np.ndarray, land) -> float:
    """Smallest distance (m) of the densified track from the land polygons (negative: on land)."""
    P = densify(samples)[:, :2]
    pts = shapely.points(P)
    d = shapely.distance(land, pts)
    inside = shapely.contains(land, pts)
    return float(np.where(inside, -1.0, d).min())


def coast_problem(current=UniformCurrent(0.3, 0.2)) -> tuple[PathProblem, object]:
    """A peninsula from the south between start and goal: the path must round its tip."""
    land = shapely.union_all([box(1300, -1500, 1700, 300), box(2300, 500, 2600, 1500)])
    terrain = Terrain.from_polygons(land, (-500.0, 3500.0), (-1500.0, 1500.0), resolution_m=10.0, margin_m=200.0)
    prob = PathProblem(start=[0.0, 0.0, 10.0], goal=[3000.0, 0.0, 10.0], current=current,
                       vehicle=VehicleLimits(), terrain=terrain,
                       bounds=((-500.0, 3500.0), (-1500.0, 1500.0), (0.0, 100.0)), name="coast")
    return prob, land


# --------------------------------------------------------------------------- lattice pieces


def test_stencil_sizes_and_angular_bound():
    assert len(stencil(3)) == 32 and len(stencil(4)) == 48 and len(stencil(5)) == 80
    s = stencil(4)
    assert all(math.gcd(int(i), int(j)) == 1 for i, j in s)
    # largest gap of radius 4: between (1, 0) and (4, 1), atan(1/4)
    assert angular_bound(s) == pytest.approx(1 / math.cos(math.atan(0.25) / 2) - 1, rel=1e-12)
    assert angular_bound(stencil(5)) < angular_bound(s)


def test_edge_times_match_closed_form_in_uniform_current():
    fld = UniformCurrent(0.8, -0.5)
    a = np.array([[0.0, 0.0], [10.0, 5.0], [0.0, 0.0]])
    b = np.array([[100.0, 0.0], [-40.0, 80.0], [0.0, -60.0]])
    fwd, bwd = edge_times(fld, 2.5, a, b, 10.0, 0.0, 3, both=True)
    for k in range(3):
        assert fwd[k] == pytest.approx(straight_uniform_time(np.r_[b[k] - a[k], 0], [0.8, -0.5, 0], 2.5), rel=1e-12)
        assert bwd[k] == pytest.approx(straight_uniform_time(np.r_[a[k] - b[k], 0], [0.8, -0.5, 0], 2.5), rel=1e-12)
    # a current stronger than V across the edge: infeasible, inf
    assert np.isinf(edge_times(UniformCurrent(0.0, 3.0), 2.5, a[:1], b[:1], 10.0, 0.0, 2))[0]


def test_time_dependent_dijkstra_equals_csgraph_on_a_steady_field():
    prob = vortex_problem(3)
    a = lattice_shortest_path(prob, h=50.0, radius=4, time_dependent=False)
    b = lattice_shortest_path(prob, h=50.0, radius=4, time_dependent=True)
    assert a.mode == "steady" and b.mode == "time-dependent"
    # same lattice, same law; only the sub-piece counts of short edges differ
    assert b.time_s == pytest.approx(a.time_s, rel=2e-4)


def test_fillet_keeps_ends_and_turns_within_the_radius():
    P = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [200.0, 100.0]])
    F = fillet_polyline(P, 20.0, step_m=2.0)
    assert np.allclose(F[0], P[0]) and np.allclose(F[-1], P[-1])
    d = np.diff(F, axis=0)
    yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ds = np.linalg.norm(d, axis=1)
    curv = np.abs(np.diff(yaw)) / (0.5 * (ds[1:] + ds[:-1]))
    assert curv.max() <= 1 / 20.0 * 1.05


# --------------------------------------------------------------------------- known answers


def test_zermelo_reference_within_half_percent():
    res = make("path", "reference:refine=false").plan(zermelo_problem(), Termination(wall_s=30), seed=0)
    assert res.status == Status.VALID and res.valid
    assert abs(res.travel_time_s - ZERMELO_OPTIMUM_S) / ZERMELO_OPTIMUM_S < 0.005
    assert res.travel_time_s < 1200.0 - 15.0  # clearly below the straight line
    # the polished reference is in fact much closer than the spec asks
    assert abs(res.travel_time_s - ZERMELO_OPTIMUM_S) / ZERMELO_OPTIMUM_S < 2e-4
    assert 0 <= res.info["bound_rel"] < 1e-3
    assert "discretisation bound" in res.message


def test_zermelo_pure_lattice_and_its_bound():
    res = make("path", "reference:polish=false,check=false,refine=false").plan(zermelo_problem(),
                                                                             Termination(wall_s=30), seed=0)
    assert res.valid and res.info["stage"] == "lattice"
    err = (res.travel_time_s - ZERMELO_OPTIMUM_S) / ZERMELO_OPTIMUM_S
    assert 0 < err < 0.005
    # the reported bound (stencil's angular bound) covers the lattice's real error
    assert res.info["bound_rel"] >= err


def test_uniform_current_reference_is_the_closed_form():
    prob = uniform_problem()
    exact = straight_uniform_time(prob.goal - prob.start, [0.8, -0.5, 0.0], 2.5)
    res = make("path", FAST).plan(prob, Termination(wall_s=30), seed=0)
    assert res.valid
    assert abs(res.travel_time_s - exact) / exact < 0.005
    assert res.travel_time_s == pytest.approx(exact, rel=1e-6)  # the direct edge wins


# --------------------------------------------------------------------------- obstacles, coast


@pytest.fixture(scope="module")
def vortex_result():
    prob = vortex_problem(4)
    return prob, make("path", "reference").plan(prob, Termination(wall_s=60), seed=0)


def test_vortex_obstacles_zero_collisions(vortex_result):
    prob, res = vortex_result
    assert res.status == Status.VALID and res.valid and res.violation == 0.0
    assert obstacle_clearance(res.samples, prob.obstacles, prob.k_sigma) >= prob.clearance_m - 1e-6
    # better than the lattice it started from, and than the straight line would be
    assert res.travel_time_s <= res.info["lattice_time_s"] + 1e-6
    straight = evaluate_paths(prob, np.linspace(prob.start, prob.goal, 400)[None])
    assert straight.violations["collision"][0] > 0  # the straight line collides: one obstacle sits on it
    assert "run1" in res.info and res.info["bound_rel"] < 3e-3
    # seed 4: the 3-D casadi refinement dives under the edge of a sphere and gains ~0.1 %
    if res.info.get("refine", {}).get("kept"):
        assert res.info["stage"] == "refined" and 0 < res.info["refine_gain_rel"] <= res.info["bound_rel"]
        assert res.samples[:, 2].max() > prob.start[2] + 1.0


def test_vortex_work_is_recorded(vortex_result):
    _, res = vortex_result
    assert res.stopped_by == "converged" and res.work_unit == "lattice nodes" and res.work_done > 1000


def test_coast_zero_collisions():
    prob, land = coast_problem()
    res = make("path", FAST).plan(prob, Termination(wall_s=60), seed=0)
    assert res.valid, res.message
    assert land_clearance(res.samples, land) >= prob.clearance_m - 10.0  # raster: about one 10 m cell
    assert land_clearance(res.samples, land) > 0
    assert np.max(res.samples[:, 1]) > 300.0  # went round the tip


def test_deterministic():
    prob = vortex_problem(7)
    a = make("path", FAST).plan(prob, Termination(wall_s=60), seed=0)
    b = make("path", FAST).plan(prob, Termination(wall_s=60), seed=5)
    assert np.array_equal(a.samples, b.samples) and a.travel_time_s == b.travel_time_s


@pytest.mark.capped
def test_time_budget_is_respected():
    res = make("path", "reference").plan(vortex_problem(2), Termination(wall_s=2.0), seed=0)  # with refine and check
    assert within_cap(res, 2.0)  # the cap, set-up included
    assert res.status in (Status.VALID, Status.TIMEOUT, Status.VIOLATING)
    assert res.samples is not None


def test_the_straight_line_fallback_is_judged_honestly():
    """A coastal leg whose lattice cannot run within the cap: the attached straight
    line crosses the peninsula, so it is invalid (status timeout), however few samples."""
    prob, _ = coast_problem()
    res = make("path", "reference").plan(prob, Termination(wall_s=1e-3), seed=0)
    assert res.stopped_by == "wall_clock" and res.status == Status.TIMEOUT
    assert not res.valid and res.violations["collision"] > 0 and "straight line" in res.message
    open_water = make("path", "reference").plan(uniform_problem(), Termination(wall_s=1e-3), seed=0)
    # in open water the same line is valid, and its time is the honest crab-law time
    assert open_water.valid and open_water.travel_time_s == pytest.approx(
        straight_uniform_time(open_water.samples[-1] - open_water.samples[0], [0.8, -0.5, 0.0], 2.5), rel=1e-9)


def test_start_equal_to_goal_is_the_trivial_path():
    p = uniform_problem()
    same = PathProblem(start=p.start, goal=p.start, current=p.current, bounds=p.bounds)
    for spec in ("reference", "straight", "firefly:iterations=2", "ompl:iterations=50", "casadi"):
        res = make("path", spec).plan(same, Termination(wall_s=30), seed=0)
        assert res.valid and res.travel_time_s == pytest.approx(0.0, abs=1e-9), (spec, res.message)


# --------------------------------------------------------------------------- evolving field


def test_time_dependent_reference_in_an_evolving_field():
    prob = vortex_problem(5, evolve=True)
    assert not prob.current.steady
    res = make("path", "reference:check=false,refine=false,h_m=35").plan(prob, Termination(wall_s=60), seed=0)
    assert res.valid and res.info["run0"]["lattice_seconds"] >= 0
    lat = lattice_shortest_path(prob, h=35.0, radius=4)
    assert lat.mode == "time-dependent"
    # the time-dependent lattice is no worse than the path planned in the field frozen at t0
    frozen = lattice_shortest_path(prob, h=35.0, radius=4, time_dependent=False)
    t_td = evaluate_paths(prob, to_3d(fillet_polyline(lat.points, 1e-3, 5.0), 10, 10)[None]).time_s[0]
    t_fr = evaluate_paths(prob, to_3d(fillet_polyline(frozen.points, 1e-3, 5.0), 10, 10)[None]).time_s[0]
    assert t_td <= t_fr * (1 + 2e-4)
    assert res.travel_time_s <= t_td + 1e-6


def test_moving_obstacle_is_avoided_where_it_is_when_the_vehicle_passes():
    drift = UniformCurrent(0.0, 0.6)
    # starts 420 m south of the straight line at x = 1500 and drifts north across it
    obs = Obstacles([[1500.0, -420.0, 10.0]], [80.0], [4.0], [True], drift=drift, uncertainty_rate=0.02)
    prob = PathProblem(start=[0, 0, 10], goal=[3000, 0, 10], current=UniformCurrent(0.3, 0.0), obstacles=obs,
                       bounds=((-500, 3500), (-1500, 1500), (0, 100)))
    straight = evaluate_paths(prob, np.linspace(prob.start, prob.goal, 600)[None])
    assert straight.violations["collision"][0] > 0  # the obstacle crosses the line as the vehicle passes
    res = make("path", FAST).plan(prob, Termination(wall_s=60), seed=0)
    assert res.valid, res.message
    assert res.info["run0"]["lattice_seconds"] >= 0 and "time-dependent" in res.message
    st = obs.at(res.sample_times)
    d = np.linalg.norm(res.samples - st.centres[:, 0, :], axis=-1) - st.inflated_radius(prob.k_sigma)[:, 0]
    assert d.min() >= prob.clearance_m - 1.0  # samples every 5 m; the obstacle moves < 2 m between them


# --------------------------------------------------------------------------- hard instances


def _ring(goal, n=16, ring_r=200.0, r=60.0):
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c = np.column_stack([goal[0] + ring_r * np.cos(ang), goal[1] + ring_r * np.sin(ang), np.full(n, goal[2])])
    return Obstacles(c, np.full(n, r), np.full(n, 2.0), np.zeros(n, bool))


def test_goal_enclosed_by_obstacles_is_infeasible_not_an_exception():
    base = zermelo_problem()
    prob = PathProblem(start=base.start, goal=base.goal, current=base.current, obstacles=_ring(base.goal),
                       bounds=base.bounds)
    res = make("path", FAST).plan(prob, Termination(wall_s=20), seed=0)
    assert res.status == Status.INFEASIBLE
    assert "no lattice path" in res.message


def test_current_stronger_than_the_vehicle_is_infeasible_not_an_exception():
    prob = PathProblem(start=[0, 0, 10], goal=[3000, 0, 10], current=UniformCurrent(-3.0, 0.0),
                       bounds=((-500, 3500), (-1000, 1000), (0, 100)))
    res = make("path", FAST).plan(prob, Termination(wall_s=20), seed=0)
    assert res.status == Status.INFEASIBLE


def test_start_inside_an_obstacle_is_reported():
    base = zermelo_problem()
    obs = Obstacles([[0.0, 0.0, 10.0]], [50.0], [1.0], [False])
    prob = PathProblem(start=base.start, goal=base.goal, current=base.current, obstacles=obs, bounds=base.bounds)
    res = make("path", FAST).plan(prob, Termination(wall_s=20), seed=0)
    assert res.status == Status.INFEASIBLE and "start" in res.message


def test_refinement_failure_is_harmless():
    # an unknown refinement planner is refused up front; a refinement that fails at run time is harmless
    with pytest.raises(SpecError, match="refine_spec"):
        make("path", "reference:check=false,refine=true,refine_spec=nosuchplanner")
    res = make("path", "reference:check=false,refine=true,refine_spec=casadi:max_iter=0").plan(
        zermelo_problem(), Termination(wall_s=30), seed=0)
    assert res.valid and res.info["refine"]["spec"] == "casadi:max_iter=0"  # kept only where it is better


def test_bad_parameters_fail_clearly():
    res = ReferencePlanner(time_dependent="maybe").plan(zermelo_problem(), Termination(wall_s=5), seed=0)
    assert res.status == Status.INVALID_INPUT and "time_dependent" in res.message
    with pytest.raises(SpecError, match="time_dependent"):
        make("path", "reference:time_dependent=maybe")
    with pytest.raises(Exception, match="no parameter"):
        make("path", "reference:nosuch=1")


def test_free_space_margin():
    prob = vortex_problem(0)
    free = FreeSpace(prob, margin_m=2.0, z_lo=10, z_hi=10)
    c = prob.obstacles.centres[0]
    r = prob.obstacles.radius[0] + prob.k_sigma * prob.obstacles.sigma[0] + prob.clearance_m
    assert not free.points_free(np.array([[c[0] + r + 1.0, c[1]]]))[0]
    assert free.points_free(np.array([[c[0] + r + 2.5, c[1]]]))[0]


def test_moving_segment_check_culls_only_obstacles_that_cannot_block():
    """The lattice's moving-obstacle check only looks at obstacles that can come near the segments, and it is
    exact (the shared linear-relative-motion clearance, no sampling): its verdicts equal the exact clearance
    of every obstacle, static and moving, without culling; every segment it calls free is free at every
    5-m sample too."""
    rng = np.random.default_rng(3)
    n = 40
    centres = np.column_stack([rng.uniform(0, 4000, n), rng.uniform(-1500, 1500, n), np.full(n, 10.0)])
    moving = rng.random(n) < 0.6
    obs = Obstacles(centres, rng.uniform(20, 120, n), rng.uniform(1, 6, n), moving,
                    drift=UniformCurrent(0.2, 0.4), uncertainty_rate=0.02)
    prob = PathProblem(start=[0, 0, 10], goal=[4000, 0, 10], current=UniformCurrent(0.3, 0.0), obstacles=obs,
                       bounds=((-500, 4500), (-2000, 2000), (0, 100)))
    free = FreeSpace(prob, z_lo=10.0, z_hi=10.0)
    blocked = 0
    for trial in range(6):
        a = np.column_stack([rng.uniform(0, 4000, 300), rng.uniform(-1500, 1500, 300)])
        b = a + rng.normal(0, 60 if trial % 2 else 400, a.shape)
        t_a = rng.uniform(0, 3000, 300)
        t_b = t_a + np.hypot(*(b - a).T) / 2.0
        got = free.segments_free_moving(a, b, t_a, t_b)
        a3 = np.column_stack([a, np.full(len(a), 10.0)])[None]
        b3 = np.column_stack([b, np.full(len(b), 10.0)])[None]
        exact, _ = obs.path_clearance(a3, b3, t_a[None], t_b[None], prob.k_sigma)  # every obstacle, exact
        want = exact[0] >= free.required_m
        assert np.array_equal(got, want)
        L = np.hypot(*(b - a).T)
        f = np.linspace(0.0, 1.0, int(np.ceil(L.max() / 5.0)) + 1)
        pts = a[:, None, :] + f[None, :, None] * (b - a)[:, None, :]
        P = np.concatenate([pts, np.full(pts.shape[:-1] + (1,), 10.0)], -1)
        sampled = obs.clearance(P, t_a[:, None] + f[None, :] * (t_b - t_a)[:, None], prob.k_sigma)
        assert (sampled[got] >= free.required_m - 1e-9).all()
        blocked += int((~want).sum())
    assert blocked > 50  # the case blocks segments, by static and by moving obstacles


def test_the_polish_stops_on_its_work_budget_not_on_the_clock():
    """With ``polish_work`` the polish stops after the SLSQP iteration that reaches it (iterations x
    variables^2), the same path twice; without it, the polish runs on and ends no slower."""
    prob = vortex_problem(7)
    spec = FAST + ",polish_work=20000"
    a, b = (make("path", spec).plan(prob, Termination(wall_s=60), seed=0) for _ in range(2))
    pol = a.info["run0"]["polish"]
    assert pol["stopped"] == "work budget" or pol["levels"][-1]["slsqp"] == "stopped by the work budget"
    assert sum(lv["work"] for lv in pol["levels"]) >= 20000
    assert np.array_equal(a.samples, b.samples)
    full = make("path", FAST).plan(prob, Termination(wall_s=60), seed=0)
    assert sum(lv["work"] for lv in full.info["run0"]["polish"]["levels"]) > 20000
    assert full.info["run0"]["polished_time_s"] <= a.info["run0"]["polished_time_s"] + 1e-9
