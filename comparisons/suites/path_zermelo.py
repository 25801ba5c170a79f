"""``path-zermelo``: legs with an analytic minimum time.

Cases: straight legs in uniform currents (the straight line is optimal, time
by the closed form :func:`models.vehicle.straight_uniform_time`) and
Zermelo's linear shear u = a y from (0, 0) to (3000, 0) m at 2.5 m/s (the
minimum time in closed form, :func:`zermelo_min_time`; for a = 5e-4 1/s it
is ``ZERMELO_OPTIMUM_S``). Metric: relative error of the travel time to the
analytic optimum (0 is optimal; a valid path can never be below it beyond the
planner's discretisation).
"""
from __future__ import annotations

import numpy as np

from comparisons.cases import (
    ZERMELO_OPTIMUM_S,
    uniform_problem,
    zermelo_min_time,
    zermelo_problem,
)
from comparisons.suites import Case, Suite, cached_problem, ratio, register_suite
from comparisons.suites.common import path_metrics

__all__ = ["PathZermelo"]

_UNIFORM = (  # (name, u, v, goal x, goal y) in m/s and m
    ("uniform-cross", 0.8, -0.5, 3000.0, 1000.0),
    ("uniform-head", -1.2, 0.4, 2500.0, -1500.0),
    ("uniform-still", 0.0, 0.0, 3000.0, 0.0),
)
_SHEAR = (5e-4, 2e-4, 8e-4)  # a, 1/s


def _problem(case: Case):
    p = case.params
    if p["kind"] == "uniform":
        return uniform_problem(p["u"], p["v"], goal=(p["gx"], p["gy"]))
    return zermelo_problem(a=p["a"])


@register_suite
class PathZermelo(Suite):
    name = "path-zermelo"
    kind = "path"
    description = ("Legs with an analytic optimum: straight legs in uniform currents (closed form) and "
                   "Zermelo's linear shear u = a*y (closed-form minimum time). Metric: relative error "
                   "of the travel time to the optimum.")
    default_planners = ("straight", "firefly", "firefly>casadi", "ompl:planner=InformedRRTstar", "reference")
    quick_planners = ("straight", "firefly")
    runs = 5
    budget_s = 10.0
    quick_runs = 2
    quick_budget_s = 1.5
    quality = "travel_time_s"
    higher_is_better = False
    metrics = ("rel_error", "travel_time_s", "length_m", "violation")
    ratio_label = "travel time / analytic optimum"
    reference_label = "analytic optimum"
    reference_budget_s = 5.0
    quick_reference_budget_s = 5.0

    def cases(self) -> list[Case]:
        out = []
        uniform = _UNIFORM[:1] if self.options.quick else _UNIFORM
        shear = _SHEAR[:1] if self.options.quick else _SHEAR
        for name, u, v, gx, gy in uniform:
            out.append(Case(name, {"kind": "uniform", "u": u, "v": v, "gx": gx, "gy": gy}))
        for a in shear:
            out.append(Case(f"zermelo-a{a:g}", {"kind": "shear", "a": a}))
        return [Case(c.name, c.params, c.size, i) for i, c in enumerate(out)]

    def problem(self, case: Case):
        return cached_problem((self.name, case.name), lambda: _problem(case))

    def reference(self, case: Case, *, seed: int, budget_s: float) -> dict:
        from models.vehicle import straight_uniform_time

        prob = self.problem(case)
        p = case.params
        if p["kind"] == "uniform":
            t = straight_uniform_time(prob.goal - prob.start, np.array([p["u"], p["v"], 0.0]), prob.vehicle.speed)
            return {"value": t, "status": "optimal", "method": "closed form (straight leg, uniform current)"}
        t = zermelo_min_time(p["a"], float(prob.goal[0] - prob.start[0]), prob.vehicle.speed)
        if p["a"] == 5e-4:
            assert abs(t - ZERMELO_OPTIMUM_S) < 1e-3, (t, ZERMELO_OPTIMUM_S)
        return {"value": t, "status": "optimal", "method": "closed form (Zermelo, linear shear)"}

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        from planners.registry import make

        prob = self.problem(case)
        res = make(self.kind, planner).plan(prob, self.budget(budget_s), seed=seed)
        return path_metrics(res, prob)

    def derive(self, metrics: dict, reference: dict | None) -> dict:
        ref = (reference or {}).get("value")
        r = ratio(metrics.get(self.quality), ref)
        return {"reference": ref, "ratio": r, "rel_error": None if r is None else r - 1.0}
