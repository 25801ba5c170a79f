"""Seeded benchmark cases shared by the comparison suites and the planner tests.

Every generator is a pure function of its seed, so a case is rebuilt
identically on any machine or worker.
"""
from __future__ import annotations

import math

import numpy as np

from models.network import OperationNetwork
from models.obstacles import Obstacles
from models.ocean import LambVortexField, ShearCurrent, UniformCurrent
from models.vehicle import VehicleLimits
from planners.base import PathProblem, RouteProblem

__all__ = [
    "ZERMELO_OPTIMUM_S",
    "zermelo_min_time",
    "coast_terrain",
    "zermelo_problem",
    "uniform_problem",
    "vortex_problem",
    "mission_route_problem",
]

#: Zermelo's shear u = a y, V = 2.5 m/s, a = 5e-4 1/s, (0,0) -> (3000,0): minimum time, s.
ZERMELO_OPTIMUM_S = 1182.9748

LOCAL_AREA_M = 3500.0  # the paper's LOP-P area: 500 x 500 pixels of 7 m


def zermelo_min_time(a: float, distance_m: float = 3000.0, speed: float = 2.5) -> float:
    """Minimum time (s) from (0, 0) to (L, 0) in u = a y at water speed V.

    Zermelo's steering law tan(theta) = p0 - a t with, by symmetry,
    T = 2 p0 / a; integrating x' = V cos(theta) + a y over the arc gives
    ``a L / V = asinh(p0) + p0 sqrt(1 + p0^2)``, solved for p0.
    """
    from scipy.optimize import brentq

    if a == 0:
        return distance_m / speed
    target = abs(a) * distance_m / speed

    def f(p):
        return math.asinh(p) + p * math.sqrt(1.0 + p * p) - target

    p0 = brentq(f, 0.0, max(1.0, target), xtol=1e-15, rtol=1e-15)
    return 2.0 * p0 / abs(a)


def zermelo_problem(a: float = 5e-4, distance_m: float = 3000.0, speed: float = 2.5) -> PathProblem:
    """Zermelo's linear shear flow u = a*y in open water, (0, 0) -> (distance, 0)."""
    return PathProblem(
        start=[0.0, 0.0, 10.0], goal=[distance_m, 0.0, 10.0],
        current=ShearCurrent(a), vehicle=VehicleLimits(speed=speed),
        bounds=((-500.0, distance_m + 500.0), (-1500.0, 1500.0), (0.0, 100.0)),
        name=f"zermelo-a{a:g}",
    )


def uniform_problem(u=0.8, v=-0.5, goal=(3000.0, 1000.0), speed: float = 2.5) -> PathProblem:
    """A straight leg in a uniform current (the straight line is time-optimal)."""
    g = np.array([goal[0], goal[1], 10.0])
    return PathProblem(
        start=[0.0, 0.0, 10.0], goal=g, current=UniformCurrent(u, v), vehicle=VehicleLimits(speed=speed),
        bounds=((-1000.0, g[0] + 1000.0), (-1500.0, g[1] + 1500.0), (0.0, 100.0)),
        name=f"uniform-{u:g},{v:g}",
    )


def vortex_problem(seed: int, max_speed: float = 2.0, n_obstacles=(2, 5), terrain=None,
                   evolve: bool = False) -> PathProblem:
    """A Lamb-vortex leg over the paper's 3.5 km x 3.5 km local area.

    3 to 6 vortices (peak speeds up to ``max_speed`` m/s, radii 200-800 m),
    static uncertain obstacles around the straight segment (eq. 4; one of
    them on it, so the straight line always collides), start on
    the west side and goal on the east side at 10 m depth.
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, 101]))
    A = LOCAL_AREA_M
    field = LambVortexField.random(rng, (0.0, A), (0.0, A), n_vortices=(3, 6), max_speed=max_speed,
                                   evolve=evolve, seed=seed)
    start = np.array([rng.uniform(200, 500), rng.uniform(500, A - 500), 10.0])
    goal = np.array([rng.uniform(A - 500, A - 200), rng.uniform(500, A - 500), 10.0])
    k = int(rng.integers(n_obstacles[0], n_obstacles[1] + 1))
    obstacles = Obstacles.random_along(start, goal, k, rng, radius_range=(60.0, 150.0), sigma_fraction=0.1,
                                       spread=0.15)
    centres = obstacles.centres * [1, 1, 0] + [0, 0, 10.0]
    if len(centres):  # one obstacle sits on the straight line: the straight path is never valid
        centres[0] = start + rng.uniform(0.3, 0.7) * (goal - start)
    obstacles = Obstacles(centres, obstacles.radius, obstacles.sigma, obstacles.moving)
    return PathProblem(
        start=start, goal=goal, current=field, vehicle=VehicleLimits(), terrain=terrain,
        obstacles=obstacles, bounds=((0.0, A), (0.0, A), (0.0, 100.0)), name=f"vortex-{seed}",
    )


def coast_terrain():
    """A synthetic coast over the local area: a southern shore and a headland
    reaching down from the north between x = 1.5 and 2.3 km (starts and goals
    of :func:`vortex_problem` stay in water)."""
    import shapely

    from models.terrain import Terrain

    A = LOCAL_AREA_M
    south = shapely.Polygon([(-500, -500), (A + 500, -500), (A + 500, 250), (2600, 380), (1500, 180), (-500, 300)])
    headland = shapely.Polygon([(1450, A + 500), (1650, 2500), (1900, 2250), (2150, 2550), (2350, A + 500)])
    return Terrain.from_polygons([south, headland], (0.0, A), (0.0, A), resolution_m=10.0, margin_m=500.0)


def mission_route_problem(seed: int, n_waypoints: int = 50, n_tasks: int = 30, budget_s: float = 10800.0,
                          speed: float = 2.5) -> RouteProblem:
    """A paper-sized mission network (eq. 1): N waypoints in 10 km x 10 km x 100 m,
    tasks on edges (weights 2-10, other edges weigh 1), still-water times
    d / V, start node 1, end node N."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 202]))
    net = OperationNetwork.random(rng, n_waypoints=n_waypoints, n_tasks=n_tasks)
    return RouteProblem(
        travel_time=net.straight_times(speed), time_budget_s=budget_s, start=0, end=n_waypoints - 1,
        edge_weight=net.weights, positions=net.positions, name=f"mission-{n_waypoints}-{seed}",
    )

