"""The baseline: fly the straight segment from start to goal."""
from __future__ import annotations

from models.spline import straight_control_points
from planners.base import Param, PathPlannerBase
from planners.path.evaluation import path_result

__all__ = ["StraightPlanner"]


class StraightPlanner(PathPlannerBase):
    """The straight line start -> goal, judged by the shared travel-time law.

    Parameters
    ----------
    n_samples : int or None
        Samples along the line (default: the problem's ``n_samples``).
    """

    name = "straight"
    summary = "straight segment start -> goal (baseline)"
    work_unit = "paths"
    params = {"n_samples": Param("int", 2, 1_000_000, none_ok=True, doc="samples along the line (none: the problem's)")}

    def __init__(self, n_samples: int | None = None):
        self.n_samples = n_samples

    def _plan(self, problem, term, rng, seed, warm_start):
        m = self.n_samples or problem.n_samples
        samples = straight_control_points(problem.start, problem.goal, m)
        return path_result(problem, samples, control_points=samples[[0, -1]], evaluations=1)
