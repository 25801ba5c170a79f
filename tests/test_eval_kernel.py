"""The compiled evaluation (models._compiled_physics) gives the numpy definition's numbers.

Verdicts must be identical; times, costs, violations and clearances equal to
1e-9 relative (1e-9 absolute where a value is about zero), on random worlds
with every kind of current (steady, evolving and layered Lamb fields,
gridded, frozen snapshots and sums, a current stronger than the vehicle),
coasts (polygons, a thin spit, the area's edge as land, raster-only land),
static and moving obstacles, and a sea floor.
"""
import math
import os

import numpy as np
import pytest
import shapely

from models import _compiled_physics as K
from models.obstacles import Obstacles
from models.ocean import (
    CurrentField,
    FrozenField,
    GriddedCurrent,
    LambVortexField,
    UniformCurrent,
)
from models.terrain import Raster, Terrain
from models.vehicle import travel_time
from planners.base import PathProblem
from planners.path.evaluation import VIOLATION_TERMS, evaluate_paths
from tests.eval_worlds import AREA, field_of, population, world

FIELDS = ("time_s", "length_m", "arrival_s", "violation", "cost", "land_clearance_m", "obstacle_clearance_m",
          "piece_land_clearance_m", "piece_obstacle_clearance_m", "energy_j")


def assert_same(a, b, what, rtol=1e-9, atol=1e-9):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    assert a.shape == b.shape, what
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    with np.errstate(invalid="ignore"):
        near = np.abs(a - b) <= atol + rtol * np.abs(b)
    bad = ~(same | near)
    assert not bad.any(), f"{what}: {a[bad][:3]} != {b[bad][:3]}"


def compare(problem, S, exact, speeds=None):
    a = evaluate_paths(problem, S, exact=exact, speeds=speeds)
    b = evaluate_paths(problem, S, exact=exact, backend="numpy", speeds=speeds)
    assert a.pieces == b.pieces
    np.testing.assert_array_equal(a.violation <= 1e-9, b.violation <= 1e-9)  # the verdicts
    for name in FIELDS:
        va, vb = getattr(a, name), getattr(b, name)
        assert (va is None) == (vb is None), name
        if vb is None:
            continue
        if name == "obstacle_clearance_m" and not exact:
            # exact below reach (the required clearance + 1 m); above it both are lower bounds
            reach = problem.clearance_m + 1.0
            low = vb < reach
            assert_same(va[low], vb[low], name)
            assert (va[~low] >= reach).all(), name
        else:
            assert_same(va, vb, name)
    for term in VIOLATION_TERMS:
        assert_same(a.violations[term], b.violations[term], term)
    return b


@pytest.mark.parametrize("chunk", range(4))
def test_the_compiled_evaluation_is_the_definition(chunk):
    judged = valid = 0
    for seed in range(chunk, 48, 4):
        p = world(seed)
        S = population(p, seed)
        for exact in (False, True):
            ev = compare(p, S, exact)
        judged += len(S)
        valid += int((ev.violation <= 1e-9).sum())
    assert 0 < valid < judged  # both verdicts occur


@pytest.mark.parametrize("chunk", range(2))
def test_the_compiled_evaluation_with_a_speed_profile_is_the_definition(chunk):
    """A speed per piece (issue 28): the travel-time law crabs each piece at its own speed, the energy is
    P(v) dt summed, the cost the energy objective; the same numbers by both backends."""
    from dataclasses import replace

    from models.energy import EnergyModel, Objective
    from models.vehicle import VehicleLimits

    for seed in range(chunk, 24, 2):
        p = world(seed)
        veh = VehicleLimits(speed=2.0, speed_range=(0.8, 3.0), energy=EnergyModel(), depth_range=(0.0, 100.0))
        p = replace(p, vehicle=veh, objective=Objective(time=0.3, energy=0.7))
        S = population(p, seed)
        V = np.random.default_rng(seed).uniform(0.8, 3.0, (S.shape[0], S.shape[1] - 1))
        ev = compare(p, S, bool(seed % 2), speeds=V)
        assert np.isfinite(ev.energy_j).all() and (ev.energy_j >= 0).all()


def test_a_population_of_one_and_a_batch_shape():
    p = world(7)
    S = population(p, 7)
    compare(p, S[4:5], False)
    a = evaluate_paths(p, S.reshape(3, 4, *S.shape[1:]))
    b = evaluate_paths(p, S.reshape(3, 4, *S.shape[1:]), backend="numpy")
    assert a.cost.shape == (3, 4)
    assert_same(a.cost, b.cost, "cost")


def test_the_firefly_population_of_a_vortex_leg():
    from comparisons.cases import coast_terrain, vortex_problem
    from models.spline import basis_matrix
    from planners.path.candidates import path_family

    for seed, terrain in ((0, None), (3, coast_terrain())):
        p = vortex_problem(seed, terrain=terrain)
        C = path_family(p, 7, 80, np.random.default_rng(seed))
        compare(p, np.matmul(basis_matrix(7, 200), C), False)


def test_a_world_the_kernels_do_not_read_is_judged_by_the_definition():
    class MyTerrain(Terrain):
        pass

    p = world(6)  # a coast
    t = p.terrain
    mine = MyTerrain(t.x_range, t.y_range, t.raster, geometry=t.geometry)
    q = PathProblem(start=p.start, goal=p.goal, current=p.current, terrain=mine, bounds=p.bounds)
    S = population(q, 6)
    assert_same(evaluate_paths(q, S).cost, evaluate_paths(q, S, backend="numpy").cost, "cost", rtol=0, atol=0)
    with pytest.raises(ValueError, match="backend"):
        evaluate_paths(q, S, backend="fortran")


# --------------------------------------------------------------------------- the travel-time law


class _Swirl(CurrentField):
    """A field without a compiled form (its velocity is called once per pass)."""

    steady = False

    def velocity(self, points, t=0.0):
        p = np.asarray(points, float)
        tt = np.broadcast_to(np.asarray(t, float), p.shape[:-1])
        out = np.zeros(p.shape)
        out[..., 0] = 0.8 * np.sin(p[..., 1] / 700.0 + tt / 900.0)
        out[..., 1] = 0.6 * np.cos(p[..., 0] / 500.0)
        return out


@pytest.mark.parametrize("kind", ["lamb", "evolving", "gridded", "frozen_sum", "uniform_strong", "shear", "swirl"])
def test_the_compiled_travel_time_is_the_definition(kind):
    rng = np.random.default_rng(11)
    field = _Swirl() if kind == "swirl" else field_of(kind, rng)
    P = rng.uniform(0, 3000, (6, 30, 3))
    P[..., 2] = rng.uniform(0, 100, (6, 30))
    P[1, 5:9] = P[1, 5]  # zero-length pieces
    t0 = rng.uniform(0, 20000, 6)  # far beyond an evolving field's first time table
    V = rng.uniform(0.5, 3.0, (6, 29))  # a speed per piece (issue 28)
    for speed in (2.5, V):
        a = travel_time(P, field, speed, t0=t0)
        b = travel_time(P, field, speed, t0=t0, backend="numpy")
        for name in ("time_s", "arrival_s", "piece_time_s", "ground_speed", "piece_length_m", "infeasible_m"):
            assert_same(getattr(a, name), getattr(b, name), name)
        np.testing.assert_array_equal(a.feasible, b.feasible)
        one = travel_time(P[0], field, speed if np.ndim(speed) == 0 else speed[0], t0=float(t0[0]))  # one path
        assert one.arrival_s.shape == (30,) and one.time_s == pytest.approx(b.time_s[0], rel=1e-12 if np.ndim(speed) == 0 else 1e-9)


def test_field_programs_give_the_fields_velocity():
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-500, 3500, (400, 2)), rng.uniform(-10, 120, 400)])
    t = rng.uniform(-100, 30000, 400)
    lamb = LambVortexField.random(rng, AREA, AREA, n_vortices=(4, 4), gamma=0.2, depth_variation=0.3, evolve=True)
    fields = [field_of(k, rng) for k in ("lamb", "evolving", "gridded", "frozen_sum", "shear")]
    fields += [lamb, FrozenField(FrozenField(lamb, 5000.0, 0.9, (0.1, 0, 0)), 100.0, 1.2, (0, 0.2, 0.01))]
    for f in fields:
        prog = K.field_program(f, float(t.max()))
        assert prog is not None
        assert_same(K.field_velocity(prog, pts, t), f.velocity(pts, t), type(f).__name__, rtol=1e-12, atol=1e-13)
    assert K.field_program(_Swirl()) is None


def test_unknown_gridded_cells_stay_unknown():
    shape = (1, 1, 4, 4)
    u = np.ones(shape)
    u[0, 0, 1, 1] = np.nan
    g = GriddedCurrent(t=[0.0], z=[0.0], y=[0, 10, 20, 30.0], x=[0, 10, 20, 30.0], u=u, v=np.zeros(shape))
    pts = np.array([[12.0, 12.0, 0.0], [25.0, 25.0, 0.0]])
    c = K.field_velocity(K.field_program(g), pts, np.zeros(2))
    assert np.isnan(c[0]).any() and np.isfinite(c[1]).all()
    tt = travel_time(np.array([[[0, 0, 0], [30, 30, 0.0]]]), g, 2.5)
    assert not tt.feasible[0] and tt.infeasible_m[0] > 0


# --------------------------------------------------------------------------- the coast


def coasts():
    ring = shapely.Point(1500, 1500).buffer(600).difference(shapely.Point(1450, 1550).buffer(200))  # a lake
    islands = shapely.MultiPolygon([shapely.box(200, 200, 700, 300), shapely.Point(2500, 700).buffer(150)])
    spit = shapely.box(1995, 2400, 2002, 3200)
    yield Terrain.from_polygons([ring, islands, spit], AREA, AREA, resolution_m=25.0, margin_m=200.0)
    values = np.ones((40, 40))
    values[10:20, 5:12] = 0.0
    values[25:27, 20:38] = 0.1
    yield Terrain(AREA, AREA, Raster(values, 0.0, 0.0, 75.0, 75.0))  # the union of cells: edges on grid lines


def test_the_coast_kernels_are_shapely():
    rng = np.random.default_rng(3)
    for terrain in coasts():
        index = terrain.coast_index
        land = terrain.land_geometry
        coords = terrain.boundary_segment_coords
        # random points, the boundary's vertices and points on its edges (the closed / open cases)
        a = np.concatenate([rng.uniform(-400, 3400, (3000, 2)), coords[:, 0],
                            0.5 * (coords[:200, 0] + coords[:200, 1])])
        d, inside = K.coast_queries(index, a)
        boundary = shapely.boundary(land)
        np.testing.assert_array_equal(d, shapely.distance(shapely.points(a), boundary))
        np.testing.assert_array_equal(inside, shapely.intersects_xy(land, a[:, 0], a[:, 1]))
        _, interior = K.coast_queries(index, a, closed=False)
        np.testing.assert_array_equal(interior, shapely.contains_xy(land, a[:, 0], a[:, 1]))
        # segments: the exact clearance of the evaluation
        b = a[:3000] + rng.normal(0, 60, (3000, 2))
        d_seg, _ = K.coast_queries(index, a[:3000], b)
        tree, _ = terrain._boundary_tree
        (qi, _), dist = tree.query_nearest(shapely.linestrings(np.stack([a[:3000], b], 1)), return_distance=True,
                                           all_matches=False)
        ref = np.full(3000, np.inf)
        np.minimum.at(ref, qi, dist)
        np.testing.assert_array_equal(d_seg, ref)


def test_the_coastal_band_of_the_signed_distance_is_shapely():
    for terrain in coasts():
        r = terrain.raster
        jj, ii = np.nonzero(np.ones(r.shape, bool))
        x, y = r.x_centres[ii[::7]], r.y_centres[jj[::7]]
        np.testing.assert_array_equal(terrain._exact_signed_distance(x, y),
                                      terrain._exact_signed_distance_shapely(x, y))


def test_land_judged_through_the_kernels_catches_a_thin_spit():
    terrain = next(coasts())
    p = PathProblem(start=[1900, 2800, 10], goal=[2100, 2800, 10], current=UniformCurrent(), terrain=terrain,
                    clearance_m=0.0, bounds=(AREA, AREA, (0, 100)))
    line = np.linspace(p.start, p.goal, 2)[None]  # one piece over a spit 7 m wide, no sample on it
    ev = evaluate_paths(p, line)
    assert ev.violations["collision"][0] > 0 and ev.land_clearance_m[0] <= 0.0
    around = np.array([[p.start, [1900, 2300, 10], [2100, 2300, 10], p.goal]])
    ev2 = evaluate_paths(p, around, exact=True)
    assert ev2.violations["collision"][0] == 0
    assert ev2.land_clearance_m[0] == pytest.approx(95.0, abs=1e-6)  # x = 1900 passes the spit (x >= 1995)


def test_obstacles_static_and_moving_are_the_definition():
    rng = np.random.default_rng(8)
    drift = UniformCurrent(0.0, 1.0)
    obs = Obstacles([[1500, -600, 10], [900, 40, 10], [2200, -30, 12]], [40, 30, 25], [2, 0, 1],
                    [True, False, True], drift=drift, dt_s=20.0)
    p = PathProblem(start=[0, 0, 10], goal=[3000, 0, 10], current=UniformCurrent(0.1, 0.0), obstacles=obs,
                    bounds=((-500, 3500), (-1000, 1000), (0, 100)), k_sigma=2.0)
    S = np.repeat(np.linspace(p.start, p.goal, 60)[None], 10, axis=0)
    S[:, 1:-1, 1] += rng.normal(0, 60, (10, 58))
    ev = compare(p, S, False)
    compare(p, S, True)
    assert (ev.violations["collision"] > 0).any()
    assert math.isfinite(float(ev.obstacle_clearance_m.min()))


def test_the_warm_up_compiles_every_kernel_signature_the_evaluation_uses():
    """After warm_up, no world (field kind, land or not, obstacles none / static / moving, sea floor or not,
    exact or not, one path or many) makes numba compile again: a planner's clock never pays for it."""
    import itertools

    import shapely
    from numba.core.registry import CPUDispatcher

    from models import _compiled_physics as K
    from models.bathymetry import Bathymetry
    from models.obstacles import Obstacles
    from models.ocean import (
        FrozenField,
        GriddedCurrent,
        LambVortexField,
        ShearCurrent,
        SumField,
        UniformCurrent,
    )
    from models.terrain import Terrain
    from planners.path import _compiled_evaluation as C
    from planners.path.evaluation import evaluate_paths
    from planners.problems import PathProblem

    def signatures():
        return sum(len(f.signatures) for f in vars(K).values() if isinstance(f, CPUDispatcher))

    C.warm_up()
    before = signatures()
    lamb = LambVortexField(np.array([[300.0, 700.0]]), np.array([500.0]), np.array([150.0]))
    evo = LambVortexField(np.array([[300.0, 700.0]]), np.array([500.0]), np.array([150.0]), gamma=0.1,
                          depth_variation=0.2, evolve=True, seed=0)
    g = np.linspace(0, 1000, 11)
    grid = GriddedCurrent(np.array([0.0, 3600.0]), np.array([0.0, 50.0]), g, g, np.full((2, 2, 11, 11), 0.2),
                          np.zeros((2, 2, 11, 11)))
    fields = [UniformCurrent(0.2, 0.1), ShearCurrent(1e-4), lamb, evo, grid, FrozenField(evo, 100.0, 1.1),
              SumField((lamb, UniformCurrent(0.1, 0)))]
    terrains = [None, Terrain.from_polygons([shapely.box(400, 400, 600, 600)], (0, 1000), (0, 1000),
                                            resolution_m=50)]
    obstacles = [None, Obstacles([[500.0, 200.0, 10.0]], [20.0], [1.0], [False]),
                 Obstacles([[500.0, 200.0, 10.0], [200.0, 500.0, 10.0]], [20.0, 20.0], [1.0, 1.0], [False, True],
                           drift=UniformCurrent(0.1, 0.0))]
    bathys = [None, Bathymetry.synthetic((0, 1000), (0, 1000), "slope", resolution_m=100.0)]
    for f, t, o, b, exact in itertools.product(fields, terrains, obstacles, bathys, (False, True)):
        p = PathProblem(start=[50, 50, 10], goal=[950, 950, 10], current=f, terrain=t, obstacles=o, bathymetry=b,
                        bounds=((0, 1000), (0, 1000), (0, 100)))
        S = np.stack([np.linspace(p.start, p.goal, 12), np.linspace(p.start, [900, 100, 10], 12)])
        S[1, -1] = p.goal
        evaluate_paths(p, S, exact=exact)
        evaluate_paths(p, S[:1], exact=exact)
        evaluate_paths(p, S, exact=exact, speeds=np.full((2, 11), 2.0))  # a speed profile (issue 28)
    assert signatures() == before


@pytest.mark.parametrize("n_threads", [2, 3])
def test_threads_give_the_serial_numbers_bit_for_bit(monkeypatch, n_threads):
    """Every kernel split across threads (row ranges, even on tiny calls) gives
    exactly the one-thread evaluation: verdicts, times, clearances, terms."""
    from models import _threads

    worlds = [world(seed) for seed in range(24)]
    pops = [population(p, seed) for seed, p in enumerate(worlds)]
    old = _threads.set_threads(1)
    try:
        serial = [[evaluate_paths(p, S, exact=ex) for ex in (False, True)] for p, S in zip(worlds, pops)]
        _threads.set_threads(n_threads)
        monkeypatch.setattr(_threads, "MIN_ITEMS", 1)
        calls = []
        real = _threads._pool

        def counting_pool(workers):
            calls.append(workers)
            return real(workers)

        monkeypatch.setattr(_threads, "_pool", counting_pool)
        for p, S, ref in zip(worlds, pops, serial):
            for ex, r in zip((False, True), ref):
                got = evaluate_paths(p, S, exact=ex)
                for name in FIELDS:
                    a, b = getattr(got, name), getattr(r, name)
                    assert (a is None) == (b is None), name
                    if a is not None:
                        np.testing.assert_array_equal(a, b, err_msg=name)
                for term in VIOLATION_TERMS:
                    np.testing.assert_array_equal(got.violations[term], r.violations[term], err_msg=term)
        assert calls and max(calls) == n_threads - 1  # the calls were really split (fewer threads on two rows)
    finally:
        _threads.set_threads(old)


def test_the_thread_count_is_checked():
    from models._threads import threads_from_env

    assert threads_from_env("3") == 3 and threads_from_env(None) >= 1 and threads_from_env(" ") >= 1
    if hasattr(os, "sched_getaffinity"):  # the default: the cores this process may use, at most 4
        assert threads_from_env(None) == min(len(os.sched_getaffinity(0)), 4)
    for bad in ("0", "-2", "two", "1.5"):
        with pytest.raises(ValueError, match="SYNCHRON_THREADS"):
            threads_from_env(bad)
