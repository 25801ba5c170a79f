"""Survey patterns as paths: judged by the shared verdict, priced both ways.

A lawnmower pattern (:mod:`models.lawnmower`) is a path like any other: its
validity and its travel time in the believed current come from the one
shared evaluation (:func:`planners.path.evaluation.path_result`) on a
:class:`PathProblem` from its entry to its exit, in the world of a template
problem (current, vehicle, land, obstacles, sea floor, clearances, search
box). A route may enter a pattern at either end, so both senses are priced.

:func:`survey_patterns` builds an area's patterns for such a world: the turn
radius from the largest current speed over the area (sampled over the times
it may be flown), and, should the verdict still find a turn too tight (a
current stronger between the samples), a radius 25 % larger, up to three
times.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from models.lawnmower import AreaPatterns, Pattern, lawnmower
from models.survey_turns import turn_radius
from planners.path.evaluation import path_result
from planners.problems import PathProblem, PathResult

__all__ = ["PricedPattern", "pattern_problem", "judge_pattern", "survey_patterns", "RADIUS_RETRIES"]

#: how many times a pattern is rebuilt with a 25 % larger turn radius when the verdict finds a turn too tight
RADIUS_RETRIES = 3


@dataclass(frozen=True)
class PricedPattern:
    """A pattern with its verdict flown forward (entry to exit) and reversed.

    forward, reverse : :class:`PathResult` of the shared evaluation.
    """

    pattern: Pattern
    forward: PathResult
    reverse: PathResult

    @property
    def valid(self) -> bool:
        return self.forward.valid and self.reverse.valid

    @property
    def times_s(self) -> tuple[float, float]:
        """Travel time (s) entry -> exit and exit -> entry in the believed current."""
        return self.forward.travel_time_s, self.reverse.travel_time_s


def pattern_problem(template: PathProblem, points) -> PathProblem:
    """The PathProblem of flying ``points`` (m, 3) from its first to its last
    point in ``template``'s world (its search box kept: the pattern must lie
    inside it)."""
    P = np.asarray(points, float)
    return dataclasses.replace(template, start=P[0], goal=P[-1], start_velocity=None, start_run_m=math.inf,
                               name=template.name or "survey pattern")


def judge_pattern(template: PathProblem, points) -> tuple[PathResult, PathResult]:
    """The shared verdict of ``points`` (m, 3) flown forward and reversed."""
    P = np.asarray(points, float)
    R = P[::-1].copy()
    return path_result(pattern_problem(template, P), P), path_result(pattern_problem(template, R), R)


def _current_bound(template: PathProblem, area, horizon_s: float) -> float:
    """The largest current speed (m/s) over the area's box (grown by 500 m) and depth, over the
    times [t0, t0 + horizon_s] (a few samples)."""
    x0, y0, x1, y1 = area.geometry.bounds
    z = area.depth_m if area.depth_m is not None else template.vehicle.depth_range
    t0 = template.start_time_s
    c = template.current.max_speed((x0 - 500.0, x1 + 500.0), (y0 - 500.0, y1 + 500.0), z_range=np.atleast_1d(z),
                                   t_range=(t0, t0 + max(horizon_s, 0.0)), n=30)
    return float(c) if math.isfinite(c) else 0.0


def survey_patterns(area, template: PathProblem, *, horizon_s: float = 0.0) -> tuple[AreaPatterns, list]:
    """``area``'s patterns (:func:`models.lawnmower.lawnmower`) in
    ``template``'s world, each with its verdict both ways
    (:class:`PricedPattern`); the current is bounded over
    ``[template.start_time_s, + horizon_s]`` (s). Raises
    :class:`models.errors.ScenarioError` naming the area's key when it cannot
    be surveyed."""
    veh = template.vehicle
    (x_range, y_range, _) = template.bounds
    R = turn_radius(veh.speed + template.corner_margin_m_s, veh.max_yaw_rate, _current_bound(template, area, horizon_s))
    for attempt in range(RADIUS_RETRIES + 1):
        built = lawnmower(area, x_range=x_range, y_range=y_range, vehicle=veh, terrain=template.terrain,
                          bathymetry=template.bathymetry, clearance_m=template.clearance_m,
                          bathymetry_clearance_m=template.bathymetry_clearance_m, turn_radius_m=R)
        priced = [PricedPattern(p, *judge_pattern(template, p.points)) for p in built.patterns]
        tight = any(r.violations.get("yaw_rate", 0.0) > 0 for pp in priced for r in (pp.forward, pp.reverse))
        if not tight or attempt == RADIUS_RETRIES:
            return built, priced
        R *= 1.25
    raise AssertionError("unreachable")
