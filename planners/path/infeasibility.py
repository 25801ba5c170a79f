"""Path problems that evidently have no valid path, and the result that says so.

Units: metres, seconds.
"""
from __future__ import annotations

import numpy as np

from planners.base import PathProblem, PathResult, Status

__all__ = ["evident_infeasibility", "infeasible_result", "labelled_if_evidently_infeasible"]


def evident_infeasibility(problem: PathProblem) -> str | None:
    """Why no valid path can exist, when that is evident, else None: the start
    or the goal lies inside an obstacle's inflated sphere (radius + k_sigma *
    sigma + clearance_m, at the start time), or closer to land than
    ``clearance_m``."""
    obs = problem.obstacles
    for name, p in (("start", problem.start), ("goal", problem.goal)):
        if obs is not None and len(obs):
            clr = obs.clearance(p[None], np.array([problem.start_time_s]), problem.k_sigma)[0]
            if (clr < problem.clearance_m).any():
                j = int(np.argmin(clr))
                return f"the {name} lies within obstacle {j}'s clearance ({clr[j]:.1f} m < {problem.clearance_m:g} m)"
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
