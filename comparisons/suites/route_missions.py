"""``route-missions``: paper-like mission networks (TOM-P, eq. 1).

Cases: :func:`comparisons.cases.mission_route_problem` (50 waypoints in
10 km x 10 km x 100 m, 30 tasks on edges weighing 2-10, other edges 1,
still-water times, 10 800 s, start node 1, end node 50), seeds 0-9.

Reference: the ``milp`` planner run once per case (cached in the store): its
proven optimum when it closes the gap, else its proven upper bound (then the
ratio is a guaranteed lower bound on the true ratio to the optimum). The
reference row keeps both (``milp_score``, ``milp_bound``, ``value_type``).

Metrics: collected weight (score), ratio = score / reference, the paper's
mission cost (eq. 17, as :func:`planners.route.data.mission_cost_value`), budget use, CPU time.
"""
from __future__ import annotations

import math

from comparisons.cases import mission_route_problem
from comparisons.suites import Case, Suite, cached_problem, ratio, register_suite
from comparisons.suites.common import route_metrics
from planners.route.data import mission_cost_value

__all__ = ["RouteMissions", "milp_reference"]


def milp_reference(problem, spec: str, *, seed: int, budget_s: float) -> dict:
    """Run the exact MILP and turn its result into a reference row."""
    from planners.base import Termination
    from planners.registry import make

    res = make("route", spec).plan(problem, Termination(float(budget_s)), seed=seed)
    proven = res.success and res.bound is not None and res.gap is not None and res.gap <= 1e-6
    if proven:
        value, kind = float(res.score), "optimum"
    elif res.bound is not None and math.isfinite(res.bound):
        value, kind = float(res.bound), "upper bound"
    else:
        value, kind = None, "none"
    return {"value": value, "value_type": kind, "status": str(res.status), "milp_score": float(res.score),
            "milp_bound": res.bound, "milp_gap": res.gap, "feasible": bool(res.feasible), "cpu_s": res.cpu_s,
            "wall_s": res.wall_s, "message": (res.message or "")[:200], "planner_spec": res.planner}


def route_run(suite, problem, planner: str, *, seed: int, budget_s: float) -> dict:
    """One route planner run with the route metrics plus the mission cost."""
    from planners.registry import make

    res = make("route", planner).plan(problem, suite.budget(budget_s), seed=seed)
    m = route_metrics(res, problem)
    m["mission_cost"] = mission_cost_value(res.time_s, problem.time_budget_s, res.score) if res.success else None
    return m


@register_suite
class RouteMissions(Suite):
    name = "route-missions"
    kind = "route"
    description = ("Paper-like mission networks (50 waypoints, 30 tasks on edges, 10 800 s): collected weight "
                   "/ the MILP optimum (or its proven bound), mission cost (eq. 17), CPU time.")
    default_planners = ("aco", "aco:variant=paper", "greedy", "greedy:local_search=true")
    quick_planners = ("aco", "greedy")
    runs = 5
    budget_s = 10.0
    quick_runs = 2
    quick_budget_s = 1.0
    n_cases = 10
    quick_cases = 2
    n_waypoints = 50
    quick_waypoints = 20
    quality = "score"
    higher_is_better = True
    metrics = ("score", "mission_cost", "budget_used", "route_nodes")
    ratio_label = "weight / MILP optimum (or bound)"
    reference_label = "MILP optimum or bound"
    reference_spec = "milp"
    reference_budget_s = 300.0
    quick_reference_budget_s = 20.0

    def cases(self) -> list[Case]:
        n = self.quick_cases if self.options.quick else self.n_cases
        w = self.quick_waypoints if self.options.quick else self.n_waypoints
        return [Case(f"mission-{w}-{s}", {"seed": s, "n_waypoints": w}, float(w), i) for i, s in enumerate(range(n))]

    def problem(self, case: Case):
        p = case.params
        return cached_problem((self.name, case.name),
                              lambda: mission_route_problem(p["seed"], n_waypoints=p["n_waypoints"]))

    def reference(self, case: Case, *, seed: int, budget_s: float) -> dict:
        return milp_reference(self.problem(case), self.reference_spec, seed=seed, budget_s=budget_s)

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        return route_run(self, self.problem(case), planner, seed=seed, budget_s=budget_s)

    def derive(self, metrics: dict, reference: dict | None) -> dict:
        ref = (reference or {}).get("value")
        return {"reference": ref, "ratio": ratio(metrics.get(self.quality), ref),
                "reference_type": (reference or {}).get("value_type")}
