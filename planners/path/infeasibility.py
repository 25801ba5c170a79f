"""Path problems that evidently have no valid path, and the result that says so.

Units: metres, seconds.
"""
from __future__ import annotations

import numpy as np

from planners.base import PathProblem, PathResult, Status

__all__ = ["evident_infeasibility", "infeasible_result", "labelled_if_evidently_infeasible", "nearest_obstacle"]


def nearest_obstacle(obstacles, point, t_s: float, k_sigma: float) -> tuple[int, float] | None:
    """(index, clearance m) of the obstacle whose inflated sphere (radius +
    ``k_sigma`` sigma, at mission time ``t_s``) is nearest to ``point`` (3,)
    m, negative inside it; None without obstacles."""
    if obstacles is None or not len(obstacles):
        return None
    clr = obstacles.clearance(np.asarray(point, float)[None], np.array([float(t_s)]), k_sigma)[0]
    j = int(np.argmin(clr))
    return j, float(clr[j])


def evident_infeasibility(problem: PathProblem) -> str | None:
    """Why no valid path can exist, when that is evident, else None: the start
    or the goal lies inside an obstacle's inflated sphere (radius + k_sigma *
    sigma + clearance_m, at the start time), or closer to land than
    ``clearance_m``."""
    for name, p in (("start", problem.start), ("goal", problem.goal)):
        near = nearest_obstacle(problem.obstacles, p, problem.start_time_s, problem.k_sigma)
        if near is not None and near[1] < problem.clearance_m:
            return f"the {name} lies within obstacle {near[0]}'s clearance ({near[1]:.1f} m < {problem.clearance_m:g} m)"
        ter = problem.terrain
        if ter is not None and getattr(ter, "has_land", True):
            sd = float(np.asarray(ter.signed_distance(p[None, :2])).reshape(-1)[0])
            if sd < problem.clearance_m:
                return f"the {name} is {sd:.1f} m from land (< clearance {problem.clearance_m:g} m)"
    return None


def infeasible_result(problem: PathProblem, reason: str, best: PathResult | None) -> PathResult:
    """An ``infeasible`` result carrying the best-effort path (if any)."""
    if best is None:
        return PathResult(status=Status.INFEASIBLE, message=reason)
    best.status = Status.INFEASIBLE
    best.message = f"{reason}; best-effort path attached ({best.message})"
    return best


def labelled_if_evidently_infeasible(problem: PathProblem, res: PathResult) -> PathResult:
    """``res`` as it is when valid or when no reason is evident; else marked
    ``infeasible`` with the reason (:func:`evident_infeasibility`), its path kept."""
    reason = None if res.valid else evident_infeasibility(problem)
    return infeasible_result(problem, reason, res) if reason else res
