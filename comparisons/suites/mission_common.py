"""Helpers of the mission suites: the seeded mission scenario, a whole
Synchron mission -> a flat row of metrics, and the base class of the seeded
mission families (``mission-montecarlo``, ``mission-stress``).

A mission suite's planner spec is ``ROUTE+PATH`` (e.g. ``aco+firefly``,
``milp+firefly>casadi``): the route planner inside TOM-P and the path planner
inside LOP-P, each a registry spec.
"""
from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np

from comparisons.suites import MAX_CASES, Case, Suite, SuiteInputError
from planners.registry import SpecError, make

__all__ = ["split_spec", "check_mission_spec", "mission_scenario", "mission_metrics", "run_mission_row",
           "SeededMissions", "SAFETY_SUMMARY"]

def split_spec(spec: str) -> tuple[str, str]:
    """``"aco+firefly>casadi"`` -> ``("aco", "firefly>casadi")``."""
    route, plus, path = spec.partition("+")
    if not plus or not route.strip() or not path.strip():
        raise SpecError(f"a mission planner spec is ROUTE+PATH (e.g. aco+firefly), got '{spec}'")
    return route.strip(), path.strip()


def check_mission_spec(spec: str) -> None:
    route, path = split_spec(spec)
    make("route", route)
    make("path", path)


def mission_scenario(seed: int, n_waypoints: int, budget_s: float, quick: bool = False, **tables):
    """The default scenario (Gulf St Vincent) re-seeded, with ``n_waypoints``
    waypoints (the last one the destination) and a time budget ``budget_s``
    (s). ``quick`` shortens the planners' budgets and thins the obstacles;
    ``tables`` (``table={key: value}``, e.g. ``current={"max_speed": 1.8}``)
    override scenario keys last (values already valid for the schema)."""
    from models.scenario import default_scenario

    s = default_scenario().with_seed(seed)
    cfg = s.config
    cfg["network"]["waypoints"] = int(n_waypoints)
    cfg["network"]["tasks"] = min(cfg["network"]["tasks"], n_waypoints * (n_waypoints - 1) // 2)
    cfg["mission"]["end"] = int(n_waypoints)
    cfg["mission"]["time_budget_s"] = float(budget_s)
    if quick:
        cfg["planners"]["route_budget_s"] = 0.5
        cfg["planners"]["path_budget_s"] = 0.3
        cfg["random_obstacles"]["count"] = 5
    for table, values in tables.items():
        cfg[table].update(values)
    return s


def _leg_min(legs: list, key: str):
    """The smallest non-None ``legs[i]["violations"][key]`` (m), or None."""
    vals = [(leg.get("violations") or {}).get(key) for leg in legs]
    vals = [float(v) for v in vals if v is not None]
    return min(vals) if vals else None


def _min_or_none(*values):
    vals = [v for v in values if v is not None]
    return min(vals) if vals else None


def _kinematic_violation(leg: dict) -> float:
    """A leg's yaw-rate and pitch violation terms in the truth (0 where absent)."""
    v = leg.get("violations") or {}
    return float(v.get("yaw_rate") or 0.0) + float(v.get("pitch") or 0.0)


def mission_metrics(rec: dict) -> dict:
    """The numbers a mission comparison summarises (times s, distance km,
    clearances m, CPU s) from a mission record (``MissionRecord.to_dict()``).

    Safety: ``hit_pieces`` (path pieces flown into land or an obstacle in the
    truth, the record's ``collisions``), ``collided`` (any), the smallest true
    clearance to land and to the obstacles over the mission (the record's
    ``min_land_clearance_m`` / ``min_obstacle_clearance_m``, or, in records
    without them, the minimum over the legs' ``violations``; None when there
    is no land / no obstacle) and ``min_true_clearance_m`` (the smaller),
    ``battery_out`` (the record's flag, or an abort for an exhausted battery),
    ``route_cut`` (tasks dropped to get home; False in records without it) and
    ``legs_over_limits``: legs whose flown track, judged in the truth, turned
    faster than the vehicle's yaw-rate limit or pitched beyond its pitch limit
    (each planned path is judged against them, the turn from the vehicle's
    heading onto a path re-planned mid-leg included; see README "Safety"):
    what is left is the truth's current, not the believed one, at the turns."""
    plans = rec["route_plans"]
    legs = rec["legs"]
    n_lopp = sum(1 + leg["path_replans"] for leg in legs)
    hits = int(rec.get("collisions") or 0)
    battery_out = (bool(rec["battery_out"]) if "battery_out" in rec
                   else "battery exhausted" in (rec.get("aborted_reason") or ""))
    over = sum(1 for leg in legs if _kinematic_violation(leg) > 1e-9)
    land = rec["min_land_clearance_m"] if "min_land_clearance_m" in rec else _leg_min(legs, "min_land_clearance_m")
    obstacle = (rec["min_obstacle_clearance_m"] if "min_obstacle_clearance_m" in rec
                else _leg_min(legs, "min_obstacle_clearance_m"))
    return {
        "status": "exact" if rec["success"] else "approximate",
        "success": bool(rec["success"]),
        "arrived": bool(rec["arrived"]),
        "aborted": bool(rec.get("route_cut", rec.get("aborted_reason"))),
        "route_cut": bool(rec.get("route_cut", False)),
        "battery_out": battery_out,
        "remaining_time_s": rec["remaining_time_s"],
        "mission_time_s": rec["time_budget_s"] - rec["remaining_time_s"],
        "weight": rec["weight_collected"],
        "n_tasks": rec["n_tasks_done"],
        "distance_km": rec["distance_m"] / 1000.0,
        "n_route_plans": len(plans),
        "n_replans": max(len(plans) - 1, 0),
        "n_legs": len(legs),
        "collisions": hits,
        "hit_pieces": hits,
        "collided": hits > 0,
        "legs_over_limits": over,
        "min_land_clearance_m": land,
        "min_obstacle_clearance_m": obstacle,
        "min_true_clearance_m": _min_or_none(land, obstacle),
        "mission_cost": plans[0]["mission_cost"] if plans and plans[0]["valid"] else None,
        "cpu_route_s": rec["cpu_route_s"],
        "cpu_path_s": rec["cpu_path_s"],
        "cpu_per_tomp_s": rec["cpu_route_s"] / max(len(plans), 1),
        "cpu_per_lopp_s": rec["cpu_path_s"] / max(n_lopp, 1),
        "cpu_s": rec["cpu_route_s"] + rec["cpu_path_s"],
        "message": (rec.get("failure") or rec.get("route_cut_reason") or rec.get("aborted_reason") or "")[:200],
    }


def run_mission_row(scenario, spec: str, seed: int, keep_legs: bool = True) -> dict:
    """Run one mission and return its metrics, with the per-leg times (for
    the Fig. 15 plot) and the Table 2 text under ``extra``."""
    from mission.report import table2
    from mission.synchron import run_mission

    route, path = split_spec(spec)
    rec = run_mission(scenario, route, path, seed=seed).to_dict()
    row = mission_metrics(rec)
    if keep_legs:
        row["extra"] = {
            "legs": [{k: leg[k] for k in ("edge", "t_path_s", "t_eps_s", "remaining_s", "replan", "plan")}
                     for leg in rec["legs"]],
            "time_budget_s": rec["time_budget_s"],
            "table2": table2(rec),
        }
    return row


#: what a seeded mission family reports over all its missions (see ``Suite.summary``)
SAFETY_SUMMARY = (("collided", "count_true"), ("hit_pieces", "sum"), ("min_true_clearance_m", "median"),
                  ("min_true_clearance_m", "min"), ("arrived", "count_true"), ("battery_out", "count_true"),
                  ("remaining_time_s", "median"), ("weight", "median"), ("legs_over_limits", "sum"))


def _int_range(text: str) -> tuple[int, int]:
    """``"20-50"`` -> (20, 50); ``"30"`` -> (30, 30)."""
    lo, _, hi = str(text).partition("-")
    return int(lo), int(hi or lo)


class SeededMissions(Suite):
    """A family of seeded missions of the default scenario, end to end.

    Case ``k`` is seed ``k`` for ``k`` in ``first_seed .. first_seed + missions - 1``
    (options ``first_seed``, default 0, and ``missions``), with a number of
    waypoints drawn in ``waypoints`` (``lo-hi``) by a generator of its own
    (a seed keeps its size whatever ``first_seed`` and ``missions``) and the
    time budget ``budget`` (s). A subclass names the family (``case_prefix``)
    and makes its world with ``tables`` (scenario overrides, see
    :func:`mission_scenario`; ``quick_tables`` on top with ``--quick``). There is no reference: the suite compares
    planner pairs (``ROUTE+PATH``)."""

    kind = "mission"
    default_planners = ("aco+firefly",)
    quick_planners = ("greedy+straight",)
    runs = 1
    budget_s = 300.0  # wall time a mission may take (the scenario sets the planners budgets)
    quick_runs = 1
    quick_budget_s = 120.0
    quality = "weight"
    higher_is_better = True
    metrics = ("weight", "n_tasks", "distance_km", "mission_time_s", "remaining_time_s", "n_replans",
               "cpu_per_tomp_s", "cpu_per_lopp_s", "collisions")
    summary = SAFETY_SUMMARY
    reference_label = ""
    n_missions = 20
    quick_missions = 2
    waypoint_range = (20, 50)
    quick_waypoint_range = (8, 12)
    mission_budget_s = 10800.0  # the battery time of a mission
    quick_mission_budget_s = 6000.0
    case_prefix: ClassVar[str] = "mission"
    #: scenario overrides of the family, {table: {key: value}}
    tables: ClassVar[dict] = {}
    #: further overrides of the ``--quick`` version (applied after ``tables``)
    quick_tables: ClassVar[dict] = {}
    #: the distributions figure's file name
    figure_name: ClassVar[str] = "missions.png"
    options_read = {"missions": "how many seeded missions", "first_seed": "the first mission's seed",
                    "waypoints": "lo-hi: the range the waypoint counts are drawn from",
                    "budget": "the missions' time budget, s"}

    def check_planner(self, spec: str) -> None:
        check_mission_spec(spec)

    def cases(self) -> list[Case]:
        from models.scenario.schema import SCHEMA

        quick = self.options.quick
        n = self.option("missions", self.quick_missions if quick else self.n_missions, int, 0, MAX_CASES)
        first = self.option("first_seed", 0, int, 0, 2 ** 32 - 1)
        wp, tb = SCHEMA["network"]["waypoints"], SCHEMA["mission"]["time_budget_s"]
        lo, hi = self.option("waypoints", self.quick_waypoint_range if quick else self.waypoint_range, _int_range,
                             wp.lo, wp.hi)
        budget = self.option("budget", self.quick_mission_budget_s if quick else self.mission_budget_s, float,
                             tb.lo, tb.hi)
        if lo > hi:
            raise SuiteInputError(f"--option waypoints: needs lo-hi with lo <= hi, got {lo}-{hi}")
        rng = np.random.default_rng(np.random.SeedSequence([2016, 14]))
        sizes = rng.integers(lo, hi + 1, size=first + n)[first:]
        return [Case(f"{self.case_prefix}-{k}", {"seed": k, "waypoints": int(w), "budget": budget}, float(w), i)
                for i, (k, w) in enumerate(zip(range(first, first + n), sizes))]

    def scenario_tables(self) -> dict:
        """The overrides of this family's scenarios: ``tables``, and with ``--quick`` ``quick_tables`` on top."""
        extra = self.quick_tables if self.options.quick else {}
        return {t: {**self.tables.get(t, {}), **extra.get(t, {})} for t in {**self.tables, **extra}}

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        p = case.params
        scen = mission_scenario(p["seed"], p["waypoints"], p["budget"], self.options.quick, **self.scenario_tables())
        return run_mission_row(scen, planner, seed=p["seed"] * 1000 + seed % 1000, keep_legs=False)

    def figures(self, report, out_dir) -> list:
        """The distributions of weight, tasks, time, distance, CPU and cost (the paper's Fig. 14)."""
        from comparisons.plots import box_figure

        panels = []
        for metric, label in (("weight", "weight collected"), ("n_tasks", "tasks done"),
                              ("mission_time_s", "mission time (s)"), ("distance_km", "distance (km)"),
                              ("cpu_s", "CPU per mission (s)"), ("mission_cost", "mission cost (eq. 17)")):
            groups = {pl: [v for v in report.values(pl, metric, successful=False) if v is not None]
                      for pl in report.planners}
            panels.append({"groups": groups, "ylabel": label, "title": label})
        return [box_figure(panels, Path(out_dir) / self.figure_name,
                           title=f"{len(report.cases)} seeded missions ({self.name})")]
