"""LOP-P (Local On-line Path Plan): a path planner behind each leg.

Each leg is planned from the vehicle's position to the next waypoint in the
current and obstacles the vehicle believes. When the world is updated
(current update, obstacles moved, a new sonar sweep) the path is re-planned
from where the vehicle is, warm-started from the old one, and the new path is
kept only if it is valid and better than the rest of the old one judged in the
same updated world (the paper's Fig. 3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from models import linalg
from models.polyline import approach, remainder
from models.spline import resample_polyline
from planners.base import PathProblem, PathResult, Termination, better
from planners.path.evaluation import path_result
from planners.problems import ProblemError
from planners.registry import make

__all__ = ["LOPP", "Belief", "Replan"]


@dataclass
class Belief:
    """What the vehicle believes at one moment: the current field, the
    obstacles (with their uncertainty), the map and the sea floor, and how
    wrong the current may be (``uncertainty``, a
    :class:`models.uncertainty.Uncertainty`; None: taken as exact), from
    which each leg's corner margin is set (:meth:`LOPP.problem`)."""

    current: object
    obstacles: object
    terrain: object
    bathymetry: object = None
    uncertainty: object = None

    def current_error_m_s(self, x_range, y_range, z_range, t_range) -> float:
        """One standard deviation (m/s) of the believed current's error along a
        track in that box (m) and time window (s)
        (:meth:`models.uncertainty.Uncertainty.current_error_m_s`; 0 without an uncertainty)."""
        if self.uncertainty is None:
            return 0.0
        return self.uncertainty.current_error_m_s(self.current, x_range, y_range, z_range, t_range)


@dataclass(frozen=True)
class Replan:
    """What a LOP-P re-plan (:meth:`LOPP.replan`) decided."""

    #: the path to follow from the vehicle's position: the new one, or the rest of the old one
    path: PathResult
    #: the vehicle follows the new path
    kept_new: bool
    #: the planner's result (its CPU time, what stopped it), followed or not
    planned: PathResult


#: the work budget of the rescue's SLSQP polish (:func:`planners.path.reference.polish_polyline`'s unit:
#: iterations x variables^2; 100 iterations on a 100-vertex polyline, about 6 s CPU here): without one it ran
#: to the 30-s cap on long legs (stress-78008: four rescues of 19 s CPU each, 29-30 s wall at a load of 5),
#: and what it returned depended on how busy the machine was
RESCUE_POLISH_WORK = 1_000_000
#: the rescue planner (the lattice reference without the check lattice and the casadi refinement)
RESCUE = f"reference:refine=false,check=false,polish_work={RESCUE_POLISH_WORK}"


class LOPP:
    """The local path planner module.

    planner : path planner spec (``firefly``, ``firefly>casadi``, ``ompl``...).
    budget : the :class:`planners.base.Termination` of one call (default: a
    30-s cap, deterministic mode); the rescue shares it.
    k_sigma, clearance_m : safety margins around obstacles (radius + k_sigma
    sigma + clearance) and land; corners are judged at the ground speed plus
    k_sigma times the believed current's error over the leg's search box
    (:meth:`Belief.current_error_m_s`). turn_margin : a margin for the vehicle's
    yaw-rate limit: paths are planned and judged within ``(1 - turn_margin)``
    of it, so that a track flown where the true current gives a ground speed
    up to ``1 / (1 - turn_margin)`` times the believed one still turns within
    the limit in the truth (a corner's yaw rate is the ground speed over its
    radius; the truth judges the real limit). margin_m : the search box
    around a leg (clipped to the area).
    objective : what the legs' planners minimise (:class:`models.energy.Objective`;
    None: the time); with a speed range on the vehicle, the speed along each
    path is a decision too.
    rescue : path planner spec called when the vehicle would otherwise have to
    follow an invalid path (the planner found none, and at a re-plan the old
    path is invalid too): the lattice reference, which finds a clear corridor
    whenever its lattice has one; "" for none. It runs on its own work budget
    (lattice nodes, and the polish's :data:`RESCUE_POLISH_WORK`: the same
    rescue however busy the machine) within what is left of the call's
    wall-clock budget.
    """

    def __init__(self, planner: str = "firefly", budget: Termination | None = None, k_sigma: float = 3.0,
                 clearance_m: float = 10.0, margin_m: float = 800.0, n_samples: int = 200,
                 rescue: str = RESCUE, turn_margin: float = 0.1, objective=None):
        if not 0.0 <= turn_margin < 0.5:
            raise ValueError(f"LOPP turn_margin must be in [0, 0.5) (got {turn_margin!r})")
        self.spec = planner
        self.planner = make("path", planner)
        self.rescue_planner = make("path", rescue) if rescue else None
        self.budget = Termination(30.0) if budget is None else budget
        self.k_sigma = k_sigma
        self.clearance_m = clearance_m
        self.margin_m = margin_m
        self.n_samples = n_samples
        self.turn_margin = turn_margin
        self.objective = objective

    def problem(self, start, goal, now: float, belief: Belief, vehicle, area_bounds, route=None,
                moving=None) -> PathProblem:
        """The leg's PathProblem; the search box covers start, goal and the
        estimated route (around land), grown by ``margin_m`` and clipped;
        its vehicle turns within ``(1 - turn_margin)`` of ``vehicle``'s
        yaw-rate limit, its corners judged at the ground speed plus k_sigma
        times the believed current's error over the search box and depth band
        while the leg is flown (:meth:`Belief.current_error_m_s`, up to four
        times the straight line's time at the cruise speed). ``moving``: (ground velocity (3,)
        m/s, straight run flown m) when the vehicle is under way (on a path, :func:`approach`; at a waypoint it
        arrived at; after a hold, the heading it held with); None at rest
        with no heading to keep (the mission's start: any heading)."""
        pts = np.vstack([np.asarray(start, float), np.asarray(goal, float)] +
                        ([np.asarray(route, float)] if route is not None else []))
        (ax0, ax1), (ay0, ay1), zr = area_bounds
        m = max(self.margin_m, 0.25 * math.dist(goal, start))
        bx = (max(ax0, pts[:, 0].min() - m), min(ax1, pts[:, 0].max() + m))
        by = (max(ay0, pts[:, 1].min() - m), min(ay1, pts[:, 1].max() + m))
        horizon = 4.0 * math.dist(goal, start) / vehicle.speed
        error = belief.current_error_m_s(bx, by, vehicle.depth_range, (float(now), float(now) + horizon))
        if self.turn_margin > 0:
            vehicle = replace(vehicle, max_yaw_rate=(1.0 - self.turn_margin) * vehicle.max_yaw_rate)
        return PathProblem(start=start, goal=goal, current=belief.current, vehicle=vehicle, terrain=belief.terrain,
                           obstacles=belief.obstacles, bathymetry=belief.bathymetry,
                           start_time_s=float(now), bounds=(bx, by, tuple(zr)),
                           k_sigma=self.k_sigma, clearance_m=self.clearance_m, n_samples=self.n_samples,
                           start_velocity=None if moving is None else moving[0],
                           start_run_m=math.inf if moving is None else float(moving[1]), objective=self.objective,
                           current_error_m_s=error)

    def plan(self, problem: PathProblem, seed: int, route=None) -> PathResult:
        """First plan of a leg; ``route`` (a polyline around land from TOM-P's
        estimate) warm-starts the search when given."""
        clock = self.budget.start()
        return self._rescue(problem, self.plan_alone(problem, seed, route), seed, clock)

    def plan_turning(self, problem: PathProblem, seed: int, route=None, alone: bool = False) -> PathResult:
        """A leg's plan from the waypoint the vehicle arrived at under way
        (``problem.start_velocity``: the path turns from the heading it
        arrived with, the turn judged as any corner); where no valid path
        leaves along that heading (a waypoint at the area's edge or close to
        land, with no room to turn) but one does from rest, that one: the
        vehicle stops at the waypoint and turns where it is, as after a hold
        (its ``info["at_rest"]`` is True; its CPU time includes the first
        attempt's). ``alone``: the planner alone (:meth:`plan_alone`), else
        with the rescue (:meth:`plan`)."""
        plan = self.plan_alone if alone else self.plan
        res = plan(problem, seed, route)
        if res.valid or problem.start_velocity is None:
            return res
        alt = plan(replace(problem, start_velocity=None, start_run_m=math.inf), seed, route)
        if not alt.valid:
            return res
        alt.cpu_s += res.cpu_s
        alt.info = {**(alt.info or {}), "at_rest": True}
        return alt

    def plan_alone(self, problem: PathProblem, seed: int, route=None) -> PathResult:
        """The leg as the planner alone plans it (no rescue); the battery
        guard prices legs ahead with it (:mod:`mission.synchron`)."""
        warm = None
        if route is not None and len(route) > 2:
            warm = path_result(problem, resample_polyline(route, problem.n_samples))
        return self.planner.plan(problem, self.budget, seed=seed, warm_start=warm)

    def _rescue(self, problem: PathProblem, res: PathResult, seed: int, clock: Termination) -> PathResult:
        """``res`` if it is valid, else the rescue planner's path when it ranks
        better (valid first, then lower cost: :func:`planners.base.better`);
        its CPU time then includes the failed attempt's. The rescue gets what
        is left of the call's wall-clock budget (``clock``, running)."""
        if self.rescue_planner is None or res.valid or clock.remaining() < 0.05:
            return res
        alt = self.rescue_planner.plan(problem, self.budget | clock, seed=seed,
                                       warm_start=res if res.samples is not None else None)
        if alt.samples is None or (res.samples is not None and not better(alt, res)):
            res.cpu_s += alt.cpu_s  # the rescue's work is the call's, taken or not
            return res
        alt.cpu_s += res.cpu_s
        alt.info = {**(alt.info or {}), "rescued": res.message}
        return alt

    def replan(self, problem: PathProblem, old: PathResult, seed: int, on_the_way: bool = True) -> Replan:
        """Fig. 3: re-plan from ``problem.start`` warm-started from the old
        path (:class:`Replan`: the path to follow, the new one or the old
        path's remainder judged in the updated world; whether it is the new
        one; the planner's result).

        On the move (``problem.start_velocity`` set) and ``on_the_way`` (the
        vehicle is flying the old path) the new path begins at a junction on
        the old path a piece ahead (:meth:`_commit_point`): the vehicle flies
        on to it while the planner works, and the turn onto the new path is
        judged there like any corner of a path; the path returned starts at
        the vehicle's position either way. Not ``on_the_way`` (it held or
        stepped away) the new path begins where it is, turning from
        ``problem.start_velocity``'s heading."""
        old_rest = path_result(problem, remainder(old.samples, problem.start))
        sub, lead = self._commit_point(problem, old) if on_the_way else (None, None)
        if sub is None:
            new, take_new = self._choose(problem, old_rest, seed)
            return Replan(new if take_new else old_rest, take_new, new)
        new, take_new = self._choose(sub, path_result(sub, remainder(old.samples, sub.start)), seed)
        if not take_new:
            return Replan(old_rest, False, new)
        follow = path_result(problem, np.vstack([lead[:-1], new.samples]), info=new.info)
        if not follow.valid and old_rest.valid:  # the stretch to the new path's start is not safe
            return Replan(old_rest, False, new)
        return Replan(follow, True, new)

    def _commit_point(self, problem: PathProblem, old: PathResult):
        """On the move: (the problem from the junction, the stretch of the old
        path flown to it (k, 3)), or (None, None) at rest, when the old path
        ends there, or without the old path's times.

        The junction is the end of the first piece of the old path that lies
        wholly ahead of the vehicle (its second sample ahead): the vehicle
        decides where it is, so the turn onto the new path may use that piece
        (the arc's first half lies on it) but nothing already flown. The
        problem from the junction has that piece as its approach (its planned
        ground velocity and length) and starts when the vehicle gets there."""
        if problem.start_velocity is None or old.samples is None or old.sample_times is None:
            return None, None
        S, T = np.asarray(old.samples, float), np.asarray(old.sample_times, float)
        i = approach(S, T, problem.start)[2]
        j = i + 2  # the junction: the end of the piece (i + 1, i + 2), wholly ahead
        if j >= len(S) - 1 or math.dist(S[j], problem.goal) < 1.0:
            return None, None
        lead = np.vstack([problem.start, S[i + 1:j + 1]])
        lead = lead[np.r_[True, np.linalg.norm(np.diff(lead, axis=0), axis=1) > 1e-6]]  # at a sample: once
        dt = float(T[j] - T[j - 1])
        piece = S[j] - S[j - 1]
        run = linalg.norm(piece)
        if dt <= 1e-9 or run <= 1e-6:
            return None, None
        t1 = float(path_result(replace(problem, goal=S[j].copy()), lead).sample_times[-1])
        sub = replace(problem, start=S[j].copy(), start_time_s=t1, start_velocity=piece / dt, start_run_m=run)
        try:
            sub.validate()
        except ProblemError:  # the junction is no place to start from (say on land)
            return None, None
        return sub, lead

    def _choose(self, problem: PathProblem, old_rest: PathResult, seed: int):
        """Plan ``problem`` warm-started from the old path's remainder
        ``old_rest`` (rescued when both fail): (the planner's result, whether
        to take it over the remainder)."""
        clock = self.budget.start()
        new = self.planner.plan(problem, self.budget, seed=seed, warm_start=old_rest)
        if not old_rest.valid:
            new = self._rescue(problem, new, seed, clock)
        take_new = new.valid and better(new, old_rest)
        if not take_new and not old_rest.valid and new.samples is not None and new.violation < old_rest.violation:
            take_new = True  # neither is valid, even after the rescue: follow the less unsafe one
        return new, take_new
