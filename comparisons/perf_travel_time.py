"""Performance of the shared travel-time law and path evaluation.

    python -m comparisons.perf_travel_time [--repeats N]

Times one evaluation of 80 candidate paths x 200 samples (a firefly
population) in a 6-vortex Lamb field over the paper's 3.5 km area: the
travel-time law alone (steady field; evolving + layered field) and the whole
shared evaluation (time, kinematics, obstacles, coast; also in the evolving
layered field, and with the default mission's coast, obstacles and current).
Prints the median of ``--repeats`` runs in milliseconds, all measured in one
run, and the speed-ups against the slower ways of doing the same work,
measured in the same run: the readable numpy definitions (``backend="numpy"``)
against the compiled kernels (the default), the population evaluated path by
path (a Python loop over 80 paths) against one call, and the layered field
through its numpy definition against its compiled kernel. (Old against new
code: ``python -m comparisons.perf``.)
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from shapely.geometry import Point

from comparisons.cases import vortex_problem
from models.ocean import LambVortexField
from models.spline import sample_spline
from models.terrain import Terrain
from models.vehicle import travel_time
from planners.base import PathProblem
from planners.path.evaluation import evaluate_paths


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm caches
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def population(rng, n_paths=80, n_ctrl=7, n_samples=200, area=3500.0):
    ctrl = rng.uniform(0, area, (n_paths, n_ctrl, 3))
    ctrl[..., 2] = rng.uniform(5, 50, (n_paths, n_ctrl))
    return sample_spline(ctrl, n_samples)


class _NumpyLamb:
    """The same field evaluated through :meth:`LambVortexField.velocity_reference`."""

    def __init__(self, field):
        self.field = field

    def __getattr__(self, name):
        return getattr(self.field, name)

    def velocity(self, points, t=0.0):
        return self.field.velocity_reference(points, t)


def _mission_leg():
    """The default scenario's leg in its current frozen at 1000 s (what LOP-P believes), with its
    coast, obstacles (static and moving) and sea floor, and a firefly-like population for it."""
    from mission.problems import leg_problem
    from models.ocean import FrozenField
    from models.scenario import load_scenario
    from models.spline import basis_matrix
    from planners.path.candidates import path_family

    sc = load_scenario()
    p0 = leg_problem(sc)
    p = PathProblem(start=p0.start, goal=p0.goal, current=FrozenField(sc.current(), 1000.0), vehicle=p0.vehicle,
                    terrain=p0.terrain, obstacles=p0.obstacles, bathymetry=p0.bathymetry, start_time_s=1000.0,
                    bounds=p0.bounds)
    return p, np.matmul(basis_matrix(7, 200), path_family(p, 7, 80, np.random.default_rng(1)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=50)
    args = ap.parse_args(argv)
    from planners.path._compiled_evaluation import warm_up

    warm_up()
    rng = np.random.default_rng(0)
    field = LambVortexField.random(rng, (0, 3500), (0, 3500), n_vortices=(6, 6), max_speed=2.0)
    evolving = LambVortexField(field.centres, field.strengths, field.radii, gamma=0.1, depth_variation=0.2,
                               evolve=True, seed=1)
    S = population(rng)
    few = max(args.repeats // 5, 3)
    base = vortex_problem(0)
    island = Terrain.from_polygons([Point(1750, 1750).buffer(300)], (0, 3500), (0, 3500), resolution_m=10)
    problem = PathProblem(start=base.start, goal=base.goal, current=field, vehicle=base.vehicle, terrain=island,
                          obstacles=base.obstacles, bounds=base.bounds)
    layered = PathProblem(start=base.start, goal=base.goal, current=evolving, vehicle=base.vehicle,
                          obstacles=base.obstacles, bounds=base.bounds)
    leg, S_leg = _mission_leg()
    cases = [
        ("travel time, steady 6-vortex field", lambda b: travel_time(S, field, 2.5, backend=b), args.repeats),
        ("travel time, evolving + layered 6-vortex field", lambda b: travel_time(S, evolving, 2.5, backend=b), few),
        ("whole evaluation (law, kinematics, 2-5 obstacles, coast)", lambda b: evaluate_paths(problem, S, backend=b),
         args.repeats),
        ("whole evaluation, evolving + layered field, obstacles", lambda b: evaluate_paths(layered, S, backend=b),
         few),
        ("whole evaluation, default mission leg (Gulf coast, 25 obstacles)",
         lambda b: evaluate_paths(leg, S_leg, backend=b), few),
    ]
    rows = [(name, _median_ms(lambda: fn("compiled"), n), _median_ms(lambda: fn("numpy"), min(n, few)))
            for name, fn, n in cases]
    ratios = [
        ("whole evaluation: path-by-path loop / one call",
         _median_ms(lambda: [evaluate_paths(problem, S[i:i + 1]) for i in range(len(S))], few), rows[2][1]),
        ("evolving + layered field: numpy definition / its compiled kernel (models._lamb_kernel)",
         _median_ms(lambda: travel_time(S, _NumpyLamb(evolving), 2.5, backend="numpy"), few),
         _median_ms(lambda: travel_time(S, evolving, 2.5, backend="numpy"), few)),
    ]
    print(f"80 paths x 200 samples, median of {args.repeats} runs ({few} for the slow ones)")
    print(f"{'what':<66} {'compiled ms':>11} {'numpy ms':>9} {'ratio':>7}")
    for name, fast, slow in rows:
        print(f"{name:<66} {fast:>11.2f} {slow:>9.2f} {slow / fast:>6.1f}x")
    print(f"{'speed-up (same run)':<66} {'slow ms':>11} {'fast ms':>9} {'ratio':>7}")
    for name, slow, fast in ratios:
        print(f"{name:<66} {slow:>11.2f} {fast:>9.2f} {slow / fast:>6.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
