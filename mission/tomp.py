"""TOM-P (Task Organize Mission Plan): a route planner behind the mission.

From the network, the current waypoint, the remaining time and the edges
already travelled, TOM-P builds a :class:`planners.base.RouteProblem` with
honest edge-time estimates (:mod:`mission.estimates`: around land, in the
forecast current), asks the route planner chosen by name, and returns a
:class:`RoutePlan`: the waypoint sequence with the expected time T_eps of
each leg, as recorded in the paper's Table 2.

Given the edges' time distributions (:class:`mission.risk.EnsembleLegTimes`)
a plan states P_home, the probability of getting home with it; given a
:class:`mission.chance.ChanceConstraint` as well, TOM-P plans the route with
the most weight whose P_home is at least 1 - eps: any route planner searches
the constraint's deterministic equivalent (a quantile-like time per edge,
linear in the route, so the MILP takes it as it is), the chosen route is
checked by the members' route times and the search re-run with the share it
needed (:mod:`mission.chance`).

On a battery in watt-hours (``unit = "Wh"``, issue 28) the route is planned
within the energy that remains: the RouteProblem's edge costs and budget are
the edges' estimated energies (Wh) and what the battery holds, and the plan
carries each leg's expected energy E_eps beside its expected time; P_home and
the chance constraint are on time, so a battery takes the learned reserve
(the mission's guard, docs/energy.md).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from mission.estimates import EdgeEstimates, edge_geometry, estimate_edges
from planners.base import RouteProblem, RouteResult, Status, Termination
from planners.registry import make
from planners.route.data import mission_cost_value

__all__ = ["TOMP", "RoutePlan"]


@dataclass
class RoutePlan:
    """One TOM-P plan (a Table 2 header row). Node indices are 0-based."""

    sequence: list
    t_eps_s: list
    n_tasks: int
    weight: float
    valid: bool
    mission_cost: float
    cpu_s: float
    t_m_s: float
    t_total_s: float
    estimator: str
    status: str
    message: str
    planner: str
    routes: dict = field(default_factory=dict, repr=False)
    result: RouteResult | None = field(default=None, repr=False)
    #: P_home of the route (mission.risk.HomeEstimate; None without the edges' distributions)
    home: object | None = None
    #: the chance constraint's search: its deterministic equivalent in words and the searches run ("" / 0: none)
    equivalent: str = ""
    search_rounds: int = 0
    #: the legs' expected energies E_eps (Wh) on a battery in Wh, else None
    e_eps_wh: list | None = None
    #: the unit the route was planned in: "s" (time) or "Wh" (energy); t_total_s is then the energy left (Wh)
    unit: str = "s"

    def expected(self, k: int) -> float:
        """Leg k's expected amount in the plan's unit (T_eps s, or E_eps Wh)."""
        return self.t_eps_s[k] if self.unit == "s" else self.e_eps_wh[k]

    def leg_route(self, k: int, positions) -> np.ndarray:
        """The polyline the estimate assumed for leg k (m)."""
        i, j = self.sequence[k], self.sequence[k + 1]
        return self.routes.get((i, j), np.array([positions[i], positions[j]], float))

    def to_record(self) -> dict:
        d = self._time_record()
        if self.unit == "Wh":  # on a battery: the energies (a time-budget plan is recorded as before)
            d.update(t_total_s=None, e_eps_wh=[float(e) for e in self.e_eps_wh],
                     e_m_wh=float(sum(self.e_eps_wh)), e_total_wh=float(self.t_total_s))
        return d

    def _time_record(self) -> dict:
        return {
            "sequence": [int(i) + 1 for i in self.sequence],
            "t_eps_s": [float(t) for t in self.t_eps_s],
            "n_tasks": self.n_tasks, "weight": self.weight, "valid": self.valid,
            "mission_cost": self.mission_cost, "cpu_s": self.cpu_s, "t_m_s": self.t_m_s,
            "t_total_s": self.t_total_s, "estimator": self.estimator, "status": self.status,
            "message": self.message, "planner": self.planner,
            "stopped_by": self.result.stopped_by if self.result is not None else "",
            "optimal": self.result.optimal if self.result is not None else None,
            "gap": self.result.gap if self.result is not None else None,
            "work_done": self.result.work_done if self.result is not None else 0,
            "work_unit": self.result.work_unit if self.result is not None else "",
            **_home_record(self.home), "equivalent": self.equivalent, "search_rounds": self.search_rounds,
        }


def _home_record(home) -> dict:
    """A plan's P_home, the quantile of its time used and K (None each without an estimate)."""
    if home is None:
        return {"p_home": None, "quantile_s": None, "quantile": None, "members": None}
    return {"p_home": float(home.p_home), "quantile_s": float(home.quantile_s), "quantile": 1.0 - float(home.risk),
            "members": int(home.members)}


class TOMP:
    """The mission planner module.

    planner : route planner spec (``aco``, ``milp``, ``greedy``, chains...).
    budget : the :class:`planners.base.Termination` of one call (default: a
    60-s cap, deterministic mode). estimator : edge-time estimator name.
    reserve_fraction : share of the remaining time kept in reserve (the route
        is planned for ``(1 - reserve_fraction) * remaining``), so forecast
        errors on the last legs do not run the battery flat; a plan may be
        given its own (the mission's battery guard gives each plan the share
        it keeps back).
    """

    def __init__(self, planner: str = "aco", budget: Termination | None = None, estimator: str = "water-forecast",
                 reserve_fraction: float = 0.03, clearance_m: float = 30.0, unit: str = "s", objective=None):
        if unit not in ("s", "Wh"):
            raise ValueError(f"TOMP unit must be 's' (time) or 'Wh' (energy), got {unit!r}")
        self.spec = planner
        self.planner = make("route", planner)
        self.budget = Termination(60.0) if budget is None else budget
        self.estimator = estimator
        self.reserve_fraction = reserve_fraction
        self.clearance_m = clearance_m
        #: the budget's unit: "s" (a time budget) or "Wh" (a battery in watt-hours)
        self.unit = unit
        #: LOP-P's objective (models.energy.Objective): the speeds the edges are estimated at
        self.objective = objective
        self._geometry = None  # (network, terrain, geometry): the edges' polylines, computed once

    def geometry(self, network, terrain, bounds=None):
        """The edges' polylines (:class:`mission.estimates.EdgeGeometry`:
        water routes around land for the ``water-forecast`` estimator),
        computed once per network and terrain."""
        cached = self._geometry
        if cached is None or cached[0] is not network or cached[1] is not terrain:
            kw = {} if bounds is None else {"x_range": bounds[0], "y_range": bounds[1]}
            geo = edge_geometry(network.positions, terrain, self.clearance_m,
                                detour=self.estimator == "water-forecast", **kw)
            self._geometry = cached = (network, terrain, geo)
        return cached[2]

    def estimates(self, network, vehicle, current, terrain, now: float, bounds=None) -> EdgeEstimates:
        """Edge times in ``current`` from time ``now``, along :meth:`geometry`.
        On a battery in Wh, or where the speed is a decision, the edges are
        flown at the objective's speeds and their energies estimated too."""
        kw = {}
        if self.unit == "Wh" or vehicle.decides_speed:
            kw = {"vehicle": vehicle, "objective": self.objective}
        if self.estimator == "straight-still":
            return estimate_edges(network.positions, vehicle.speed, None, None, self.estimator, **kw)
        if bounds is not None:  # (the area the detours round strong water stay in)
            kw |= {"x_range": bounds[0], "y_range": bounds[1]}
        return estimate_edges(network.positions, vehicle.speed, current, terrain, self.estimator, t0=now,
                              clearance_m=self.clearance_m, geometry=self.geometry(network, terrain, bounds), **kw)

    def costs(self, est: EdgeEstimates) -> np.ndarray:
        """The edges' costs in the budget's unit: times (s), or energies (Wh) on a battery."""
        return est.times if self.unit == "s" else est.energy_wh

    def route_problem(self, network, node: int, remaining_s: float, used_edges, est: EdgeEstimates,
                      name: str = "", reserve_fraction: float | None = None) -> RouteProblem:
        """The RouteProblem from ``node`` within ``remaining_s`` less the
        reserve (``reserve_fraction``; None: the module's)."""
        share = self.reserve_fraction if reserve_fraction is None else reserve_fraction
        return RouteProblem(
            travel_time=self.costs(est), time_budget_s=max(remaining_s * (1.0 - share), 0.0),
            start=int(node), end=int(network.end), edge_weight=network.weights, used_edges=frozenset(used_edges),
            positions=network.positions, name=name)

    def plan(self, network, node: int, remaining_s: float, used_edges, est: EdgeEstimates, seed: int,
             warm_start: RouteResult | None = None, reserve_fraction: float | None = None, leg_times=None,
             chance=None, risk: float = 0.001) -> RoutePlan:
        """A route from ``node`` to the network's end within ``remaining_s``
        (in the budget's unit: s, or Wh on a battery) less the reserve
        (``reserve_fraction``; None: the module's).

        leg_times : the edges' time distributions at this plan's time
            (:class:`mission.risk.EnsembleLegTimes`, point estimates
            ``est.times``): the plan states its P_home (at ``1 - risk``).
        chance : a :class:`mission.chance.ChanceConstraint` (with
            ``leg_times``): the route with the most weight whose P_home is at
            least ``1 - chance.risk``, planned for all of ``remaining_s``
            (the reserve is the constraint's). The plan's CPU time is the
            whole call's (searches, edge statistics, checks)."""
        cpu0 = time.process_time()
        if chance is not None and self.unit != "s":
            raise ValueError("TOM-P's chance constraint is on time: a battery in Wh plans with a reserve")
        if chance is not None:
            res, home, rounds, equivalent = self._chance_plan(network, node, remaining_s, used_edges, est, seed,
                                                             warm_start, leg_times, chance)
        else:
            problem = self.route_problem(network, node, remaining_s, used_edges, est,
                                         reserve_fraction=reserve_fraction)
            res = self.planner.plan(problem, self.budget, seed=seed, warm_start=warm_start)
            seq = [int(i) for i in res.sequence] if res.feasible else []
            home = leg_times.home(seq, remaining_s, risk) if leg_times is not None and len(seq) > 1 else None
            rounds, equivalent = 0, ""
        seq = [int(i) for i in res.sequence] if res.feasible else []
        legs = list(zip(seq[:-1], seq[1:]))
        t_eps = [float(est.times[a, b]) for a, b in legs]
        e_eps = None if self.unit == "s" or est.energy_wh is None else [float(est.energy_wh[a, b]) for a, b in legs]
        w = [float(network.weights[a, b]) for a, b in legs]
        n_tasks = int(sum(bool(network.task[a, b]) for a, b in legs))
        t_m = float(sum(t_eps))
        spent = t_m if e_eps is None else float(sum(e_eps))  # the route's expected amount in the budget's unit
        return RoutePlan(
            sequence=seq, t_eps_s=t_eps, n_tasks=n_tasks, weight=float(sum(w)), valid=bool(res.feasible and seq),
            mission_cost=mission_cost_value(spent, remaining_s, sum(w)) if seq else float("inf"),
            cpu_s=res.cpu_s if leg_times is None else time.process_time() - cpu0,
            t_m_s=t_m, t_total_s=float(remaining_s), estimator=est.estimator, status=res.status.value,
            message=res.message, planner=res.planner,
            routes={k: v for k, v in est.routes.items() if k in set(legs)}, result=res, home=home,
            equivalent=equivalent, search_rounds=rounds, e_eps_wh=e_eps, unit=self.unit)

    def _chance_plan(self, network, node, remaining_s, used_edges, est, seed, warm_start, leg_times, chance):
        """The chance-constrained search (:meth:`ChanceConstraint.plan`): (the
        result, marked infeasible when no route passed the check; its P_home;
        the searches run; the equivalent in words)."""
        base = self.route_problem(network, node, remaining_s, used_edges, est, reserve_fraction=0.0)

        def solve(times, budget_s):
            problem = replace(base, travel_time=times, time_budget_s=budget_s)
            return self.planner.plan(problem, self.budget, seed=seed, warm_start=warm_start)

        cp = chance.plan(solve, leg_times, remaining_s)
        res = cp.result if cp.ok else cp.last  # the search always runs at least once
        if not cp.ok:
            best = max((p for _, p, _ in cp.tried), default=0.0)
            res = replace(res, feasible=False, status=Status.INFEASIBLE,
                          message=f"no route reaches waypoint {network.end + 1} with P_home >= {1 - chance.risk:g} "
                                  f"(best found {best:.4f}; {res.status.value}: {res.message})")
        return res, cp.home, cp.rounds, chance.describe(cp.share)
