"""LOP-P (Local On-line Path Plan): a path planner behind each leg.

Each leg is planned from the vehicle's position to the next waypoint in the
current and obstacles the vehicle believes. When the world is updated
(current update, obstacles moved, a new sonar sweep) the path is re-planned
from where the vehicle is, warm-started from the old one, and the new path is
kept only if it is valid and better than the rest of the old one judged in the
same updated world (the paper's Fig. 3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.spline import resample_polyline
from planners.base import Budget, Deadline, PathProblem, PathResult
from planners.path.common import result_key
from planners.path.evaluation import path_result
from planners.registry import make

__all__ = ["LOPP", "Belief", "remainder"]


@dataclass
class Belief:
    """What the vehicle believes at one moment: the current field, the
    obstacles (with their uncertainty), the map and the sea floor."""

    current: object
    obstacles: object
    terrain: object
    bathymetry: object = None


def remainder(samples: np.ndarray, position) -> np.ndarray:
    """The rest of a path from the vehicle's position: the samples after the
    point of the path closest to it, with the position in front (m)."""
    S = np.asarray(samples, float)
    p = np.asarray(position, float)
    d = np.linalg.norm(S - p, axis=1)
    k = int(np.argmin(d))
    if k < len(S) - 1:
        # move on if the vehicle is past the closest sample
        ahead = np.dot(S[k + 1] - S[k], p - S[k]) > 0
        k = k + 1 if ahead else k
    rest = S[k:]
    if len(rest) == 0 or np.linalg.norm(rest[0] - p) > 1e-9:
        rest = np.vstack([p, rest])
    if len(rest) < 2:
        rest = np.vstack([p, S[-1]])
    return rest


class LOPP:
    """The local path planner module.

    planner : path planner spec (``firefly``, ``firefly>casadi``, ``ompl``...).
    budget : the :class:`planners.base.Budget` of one call (a number: the
    wall-clock cap in s, deterministic mode); the rescue shares it.
    k_sigma, clearance_m : safety margins around obstacles (radius + k_sigma
    sigma + clearance) and land. margin_m : the search box around a leg
    (clipped to the area).
    rescue : path planner spec called when the vehicle would otherwise have to
    follow an invalid path (the planner found none, and at a re-plan the old
    path is invalid too): the lattice reference, which finds a clear corridor
    whenever its lattice has one; "" for none. It runs on its own work budget
    within what is left of the call's wall-clock budget.
    """

    def __init__(self, planner: str = "firefly", budget: Budget | float = 30.0, k_sigma: float = 3.0,
                 clearance_m: float = 10.0, margin_m: float = 800.0, n_samples: int = 200,
                 rescue: str = "reference:refine=false,check=false"):
        self.spec = planner
        self.planner = make("path", planner)
        self.rescue_planner = make("path", rescue) if rescue else None
        self.budget = Budget.of(budget)
        self.k_sigma = k_sigma
        self.clearance_m = clearance_m
        self.margin_m = margin_m
        self.n_samples = n_samples

    def problem(self, start, goal, now: float, belief: Belief, vehicle, area_bounds, route=None) -> PathProblem:
        """The leg's PathProblem; the search box covers start, goal and the
        estimated route (around land), grown by ``margin_m`` and clipped."""
        pts = np.vstack([np.asarray(start, float), np.asarray(goal, float)] +
                        ([np.asarray(route, float)] if route is not None else []))
        (ax0, ax1), (ay0, ay1), zr = area_bounds
        m = max(self.margin_m, 0.25 * float(np.linalg.norm(np.asarray(goal) - np.asarray(start))))
        bx = (max(ax0, pts[:, 0].min() - m), min(ax1, pts[:, 0].max() + m))
        by = (max(ay0, pts[:, 1].min() - m), min(ay1, pts[:, 1].max() + m))
        return PathProblem(start=start, goal=goal, current=belief.current, vehicle=vehicle, terrain=belief.terrain,
                           obstacles=belief.obstacles, bathymetry=belief.bathymetry,
                           start_time_s=float(now), bounds=(bx, by, tuple(zr)),
                           k_sigma=self.k_sigma, clearance_m=self.clearance_m, n_samples=self.n_samples)

    def plan(self, problem: PathProblem, seed: int, route=None) -> PathResult:
        """First plan of a leg; ``route`` (a polyline around land from TOM-P's
        estimate) warm-starts the search when given."""
        clock = Deadline(self.budget.wall_s)
        return self._rescue(problem, self.plan_alone(problem, seed, route), seed, clock)

    def plan_alone(self, problem: PathProblem, seed: int, route=None) -> PathResult:
        """The leg as the planner alone plans it (no rescue); the battery
        guard prices legs ahead with it (:mod:`mission.synchron`)."""
        warm = None
        if route is not None and len(route) > 2:
            warm = path_result(problem, resample_polyline(route, problem.n_samples))
        return self.planner.plan(problem, budget=self.budget, seed=seed, warm_start=warm)

    def _rescue(self, problem: PathProblem, res: PathResult, seed: int, clock: Deadline) -> PathResult:
        """``res`` if it is valid, else the rescue planner's path when it ranks
        better (valid first, then lower cost: the planners' ``result_key``);
        its CPU time then includes the failed attempt's. The rescue gets what
        is left of the call's wall-clock budget (``clock``)."""
        if self.rescue_planner is None or res.valid or clock.remaining() < 0.05:
            return res
        alt = self.rescue_planner.plan(problem, budget=self.budget.with_cap(clock.remaining()), seed=seed,
                                       warm_start=res if res.samples is not None else None)
        if alt.samples is None or (res.samples is not None
                                   and result_key(res.valid, res.cost) <= result_key(alt.valid, alt.cost)):
            return res
        alt.cpu_s += res.cpu_s
        alt.info = {**(alt.info or {}), "rescued": res.message}
        return alt

    def replan(self, problem: PathProblem, old: PathResult, seed: int):
        """Fig. 3: re-plan from ``problem.start`` warm-started from the old
        path. Returns (the path to follow, whether it is the new one, the new
        planner result, the old path's remainder judged in the updated world)."""
        clock = Deadline(self.budget.wall_s)
        old_rest = path_result(problem, remainder(old.samples, problem.start))
        new = self.planner.plan(problem, budget=self.budget, seed=seed, warm_start=old_rest)
        if not old_rest.valid:
            new = self._rescue(problem, new, seed, clock)
        take_new = new.valid and (not old_rest.valid or new.cost < old_rest.cost)
        if not take_new and not old_rest.valid and new.samples is not None and new.violation < old_rest.violation:
            take_new = True  # neither is valid, even after the rescue: follow the less unsafe one
        return (new if take_new else old_rest), take_new, new, old_rest

