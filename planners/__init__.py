"""Every planning method behind one contract and one registry.

The contract (:mod:`planners.base`): ``planner.plan(problem, termination, *,
seed, warm_start)`` returns one uniform result with a status; the registry
(:mod:`planners.registry`) builds planners and chains from specs by name.

>>> from planners import Termination, make
>>> planner = make("route", "aco:ants=40")
>>> result = planner.plan(problem, Termination(wall_s=30), seed=1)   # doctest: +SKIP
"""
from planners.base import (  # noqa: F401
    PathProblem,
    PathResult,
    ProblemError,
    RouteProblem,
    RouteResult,
    Status,
    Termination,
)
from planners.registry import available, describe, make, register  # noqa: F401
