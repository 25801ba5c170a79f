"""Performance of the shared travel-time law and path evaluation.

    python -m comparisons.perf_travel_time [--repeats N]

Times one evaluation of 80 candidate paths x 200 samples (a firefly
population) in a 6-vortex Lamb field over the paper's 3.5 km area: the
travel-time law alone (steady field; evolving + layered field) and the whole
shared evaluation (time, kinematics, obstacles, coast). Prints the median of
``--repeats`` runs in milliseconds, all measured in one run, and the speed-ups
against the slower ways of doing the same work, measured in the same run:
the population evaluated path by path (a Python loop over 80 paths) against
one vectorised call, and the layered field through the readable numpy
definition against the compiled kernel.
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=50)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    field = LambVortexField.random(rng, (0, 3500), (0, 3500), n_vortices=(6, 6), max_speed=2.0)
    evolving = LambVortexField(field.centres, field.strengths, field.radii, gamma=0.1, depth_variation=0.2,
                               evolve=True, seed=1)
    S = population(rng)
    rows = [
        ("travel time, steady 6-vortex field", _median_ms(lambda: travel_time(S, field, 2.5), args.repeats)),
        ("travel time, evolving + layered 6-vortex field",
         _median_ms(lambda: travel_time(S, evolving, 2.5), max(args.repeats // 5, 3))),
    ]
    base = vortex_problem(0)
    island = Terrain.from_polygons([Point(1750, 1750).buffer(300)], (0, 3500), (0, 3500), resolution_m=10)
    problem = PathProblem(start=base.start, goal=base.goal, current=field, vehicle=base.vehicle, terrain=island,
                          obstacles=base.obstacles, bounds=base.bounds)
    rows.append(("whole evaluation (law, kinematics, 2-5 obstacles, coast)",
                 _median_ms(lambda: evaluate_paths(problem, S), args.repeats)))
    few = max(args.repeats // 5, 3)
    ratios = [
        ("travel time, steady: path-by-path loop / one vectorised call",
         _median_ms(lambda: [travel_time(S[i:i + 1], field, 2.5) for i in range(len(S))], few), rows[0][1]),
        ("evolving + layered: numpy definition / compiled kernel",
         _median_ms(lambda: travel_time(S, _NumpyLamb(evolving), 2.5), few), rows[1][1]),
        ("whole evaluation: path-by-path loop / one vectorised call",
         _median_ms(lambda: [evaluate_paths(problem, S[i:i + 1]) for i in range(len(S))], few), rows[2][1]),
    ]
    print(f"80 paths x 200 samples, median of {args.repeats} runs")
    print(f"{'what':<60} {'ms':>8}")
    for name, ms in rows:
        print(f"{name:<60} {ms:>8.2f}")
    print(f"{'speed-up (same run)':<60} {'slow ms':>8} {'ratio':>7}")
    for name, slow, fast in ratios:
        print(f"{name:<60} {slow:>8.2f} {slow / fast:>6.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
