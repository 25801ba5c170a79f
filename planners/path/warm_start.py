"""Warm starts of the B-spline planners (on-line re-planning, the paper's
Fig. 3): the old path's remainder from the vehicle's position, judged on the
new problem, and control points fitted to it.

Units: metres; samples (m, 3) m, control points (n, 3) m.
"""
from __future__ import annotations

import numpy as np

from models import linalg
from models.polyline import resampled_remainder
from planners.base import PathProblem, PathResult
from planners.path.candidates import design_matrix
from planners.path.evaluation import path_result

__all__ = ["fit_control_points", "warm_start_candidate"]


def fit_control_points(samples: np.ndarray, n_ctrl: int, start=None, goal=None,
                       corrections: int = 1) -> np.ndarray:
    """Least-squares control points (n_ctrl, 3) of a clamped cubic B-spline
    through ``samples`` (m, 3), with the first and last control points fixed
    at ``start`` / ``goal`` (default: the first and last sample).

    The samples are first parameterised by normalised arc length; then
    ``corrections`` rounds of parameter correction move each sample's
    parameter to the nearest point of the fitted curve and fit again.
    """
    S = np.asarray(samples, float)
    start = S[0] if start is None else np.asarray(start, float)
    goal = S[-1] if goal is None else np.asarray(goal, float)
    seg = np.linalg.norm(np.diff(S, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(S))
    fine = np.linspace(0.0, 1.0, 8 * len(S))
    Bf = design_matrix(fine, n_ctrl)
    for it in range(corrections + 1):
        B = design_matrix(u, n_ctrl)
        rhs = S - np.outer(B[:, 0], start) - np.outer(B[:, -1], goal)
        inner = linalg.lstsq(B[:, 1:-1], rhs)
        C = np.concatenate([start[None], inner, goal[None]], axis=0)
        if it == corrections:
            break
        curve = linalg.matmul(Bf, C)
        # nearest curve point per sample, searched in a window around the current parameter
        k = np.searchsorted(fine, u)
        w = len(fine) // 10
        cand = np.clip(k[:, None] + np.arange(-w, w + 1)[None, :], 0, len(fine) - 1)
        dist = np.linalg.norm(curve[cand] - S[:, None, :], axis=-1)
        u = fine[cand[np.arange(len(S)), np.argmin(dist, axis=1)]]
        u[0], u[-1] = 0.0, 1.0
        u = np.maximum.accumulate(u)
    return C


def warm_start_candidate(problem: PathProblem, warm_start: PathResult | None) -> PathResult | None:
    """The warm start's remainder (from the vehicle's position to the goal),
    re-evaluated on the new problem by the shared evaluation; None without a
    usable warm start. ``info["source"] = "warm_start"``."""
    if warm_start is None:
        return None
    P = resampled_remainder(getattr(warm_start, "samples", None), problem.start, problem.goal, problem.n_samples)
    if P is None:
        return None
    return path_result(problem, P, info={"source": "warm_start"})
