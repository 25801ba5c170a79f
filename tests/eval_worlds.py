"""Random worlds and populations for comparing the compiled evaluation with its numpy definition."""
import numpy as np
import shapely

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
from models.spline import sample_spline
from models.terrain import Raster, Terrain
from models.vehicle import VehicleLimits
from planners.base import PathProblem

AREA = (0.0, 3000.0)
KINDS = ("lamb", "evolving", "gridded", "frozen_sum", "uniform_strong", "shear")


def field_of(kind, rng):
    if kind == "lamb":
        return LambVortexField.random(rng, AREA, AREA, n_vortices=(2, 5), max_speed=1.5)
    if kind == "evolving":
        return LambVortexField.random(rng, AREA, AREA, n_vortices=(3, 6), max_speed=1.5, gamma=0.1,
                                      depth_variation=0.2, evolve=True, seed=int(rng.integers(100)))
    if kind == "gridded":
        shape = (3, 2, 12, 15)
        return GriddedCurrent(t=[0.0, 1500.0, 4000.0], z=[0.0, 80.0], y=np.linspace(*AREA, 12),
                              x=np.linspace(*AREA, 15), u=rng.normal(0, 0.5, shape), v=rng.normal(0, 0.5, shape))
    if kind == "frozen_sum":
        ev = LambVortexField.random(rng, AREA, AREA, n_vortices=(2, 4), max_speed=1.0, evolve=True, seed=3)
        return SumField((FrozenField(ev, float(rng.uniform(0, 3000)), 1.1, (0.05, -0.02, 0.0)),
                         UniformCurrent(0.2, -0.1)))
    if kind == "uniform_strong":  # stronger than the vehicle somewhere along some headings
        return UniformCurrent(float(rng.uniform(1.5, 3.0)), float(rng.normal(0, 0.5)))
    return ShearCurrent(float(rng.uniform(-8e-4, 8e-4)))


def terrain_of(rng, kind):
    if kind == "none":
        return None
    if kind == "raster":  # land only as forbidden cells (no polygons): the cells' union is the geometry
        values = np.ones((60, 60))
        i, j = rng.integers(10, 50, 2)
        values[j - 6:j + 6, i - 4:i + 4] = 0.0
        values[5:9, 20:45] = 0.2  # uncertain: forbidden too
        return Terrain(AREA, AREA, Raster(values, 0.0, 0.0, 50.0, 50.0), out_of_area_is_land=bool(rng.integers(2)))
    shapes = [shapely.Point(rng.uniform(600, 2400), rng.uniform(600, 2400)).buffer(rng.uniform(80, 300))
              for _ in range(int(rng.integers(1, 4)))]
    shapes.append(shapely.Polygon([(-500, -500), (3500, -500), (3500, 150), (1500, 320), (-500, 180)]))
    shapes.append(shapely.box(1490, 2600, 1497, 3500))  # a spit thinner than a cell
    return Terrain.from_polygons(shapes, AREA, AREA, resolution_m=float(rng.choice([20.0, 35.0])),
                                 margin_m=300.0, out_of_area_is_land=kind == "coast_box")


def obstacles_of(rng, field, kind):
    if kind == "none":
        return None
    n = int(rng.integers(1, 6))
    moving = rng.uniform(size=n) < (0.6 if kind == "moving" else 0.0)
    drift = UniformCurrent(float(rng.normal(0, 0.4)), float(rng.normal(0, 0.4))) if rng.integers(2) else field
    return Obstacles(np.column_stack([rng.uniform(300, 2700, (n, 2)), rng.uniform(5, 40, n)]),
                     rng.uniform(30, 150, n), rng.uniform(0, 15, n), moving, drift=drift,
                     uncertainty_rate=0.05, dt_s=float(rng.choice([20.0, 30.0])), t_ref=float(rng.uniform(0, 200)))


def world(seed):
    """A random PathProblem: a current of every kind in turn, land, obstacles, a sea floor."""
    rng = np.random.default_rng(seed)
    field = field_of(KINDS[seed % len(KINDS)], rng)
    terrain = terrain_of(rng, ("none", "coast", "coast_box", "raster")[(seed // len(KINDS)) % 4])
    obstacles = obstacles_of(rng, field, ("none", "static", "moving")[seed % 3])
    bathy = None
    if rng.integers(3) == 0:
        bathy = Bathymetry.synthetic(AREA, AREA, "seamount", resolution_m=float(rng.choice([60.0, 150.0])),
                                     deep_m=80.0, height_m=float(rng.uniform(30, 90)))
    start = np.array([rng.uniform(100, 500), rng.uniform(500, 2500), 10.0])
    goal = np.array([rng.uniform(2500, 2900), rng.uniform(500, 2500), float(rng.uniform(5, 60))])
    return PathProblem(start=start, goal=goal, current=field, vehicle=VehicleLimits(), terrain=terrain,
                       obstacles=obstacles, bathymetry=bathy, start_time_s=float(rng.uniform(0, 500)),
                       bounds=(AREA, AREA, (0.0, 100.0)), clearance_m=float(rng.choice([0.0, 10.0])),
                       k_sigma=float(rng.choice([0.0, 3.0])), current_error_m_s=0.1 if seed % 4 in (1, 2) else 0.0)


def population(problem, seed, n_paths=12, n_samples=40):
    """Spline paths from start to goal through random control points, some leaving the box or the
    depth band, a straight line, a path with repeated points, one that stops short, and a path of
    one repeated point."""
    rng = np.random.default_rng(seed)
    n_ctrl = int(rng.integers(4, 8))
    ctrl = np.empty((n_paths, n_ctrl, 3))
    ctrl[:, 0], ctrl[:, -1] = problem.start, problem.goal
    ctrl[:, 1:-1, :2] = rng.uniform(-200, 3200, (n_paths, n_ctrl - 2, 2))
    ctrl[:, 1:-1, 2] = rng.uniform(-10, 120, (n_paths, n_ctrl - 2))
    S = sample_spline(ctrl, n_samples)
    S[0] = np.linspace(problem.start, problem.goal, n_samples)
    S[1, 10:15] = S[1, 10]  # repeated points
    S[2, -1] = S[2, -2] + [5.0, 0.0, 0.0]  # stops short of the goal
    S[3] = problem.start  # no length at all
    return S
