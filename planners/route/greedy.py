"""``greedy``: the best-ratio insertion baseline (deterministic).

Start from the smallest feasible route (the fastest path start -> end, or the
empty tour), then repeatedly insert the unvisited node with the best ratio
collected gain / added time at its best edge, while the time budget allows.
Optionally polish with the shared local search (``local_search=True``).
"""
from __future__ import annotations

from planners.base import Param, RoutePlannerBase, RouteProblem, RouteResult, Status
from planners.route import data as route_data
from planners.route import moves


class GreedyPlanner(RoutePlannerBase):
    """Best-ratio insertion.

    local_search : polish the greedy route with 2-opt / or-opt / insertion /
        replacement (shared with ``aco``); off by default, so that ``greedy``
        is the plain constructive baseline.
    """

    name = "greedy"
    summary = "best-ratio insertion (gain / added time), a deterministic baseline"
    notes = "no search: quality well below aco/milp on hard instances"

    def __init__(self, local_search: bool = False):
        self.local_search = local_search

    work_unit = "constructions"
    params = {"local_search": Param("bool", doc="polish with the shared local search")}

    def _plan(self, problem: RouteProblem, term, rng, seed, warm_start) -> RouteResult:
        data = route_data.compile_problem(problem)
        why = route_data.unreachable_message(data)
        if why is not None:
            return RouteResult(status=Status.INFEASIBLE, message=why)
        route = route_data.initial_route(data)
        route = moves.insert_nodes(data, route, term)
        if self.local_search:
            route = moves.local_search(data, route, term)
        msg = "the wall-clock cap ended the insertion" if term.cap_hit else ""
        res = route_data.make_result(problem, data, route, Status.VALID, msg, evaluations=1)
        res.history = [res.score]
        res.work_done = 1
        return res
