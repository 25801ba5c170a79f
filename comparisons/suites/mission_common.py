"""Helpers of the mission suites: the seeded mission scenario, a whole
Synchron mission -> a flat row of metrics, and the base class of the seeded
mission families (``mission-montecarlo``, ``mission-stress``).

A mission suite's planner spec is ``ROUTE+PATH`` (e.g. ``aco+firefly``,
``milp+firefly>casadi``): the route planner inside TOM-P and the path planner
inside LOP-P, each a registry spec.

The seeded families fly the scenario's battery guard (``[mission] guard``,
the risk guard by default); the option ``guard=reserve`` flies the fixed
reserve instead, and ``guard=both`` flies every mission with both, on the
same world and seed, the fixed reserve's outcome in the row's ``reserve_*``
metrics. They report how well the plans' stated P_home held
(:func:`calibration_findings`: P_home bins against the arrival frequency,
with the reliability figure) and, with ``guard=both``, the weight the risk
guard gave up against the fixed reserve (:func:`guard_findings`).
"""
from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np

from comparisons.suites import MAX_CASES, Case, Suite, SuiteInputError
from planners.registry import SpecError, make

__all__ = ["split_spec", "check_mission_spec", "mission_scenario", "mission_metrics", "run_mission_row",
           "SeededMissions", "SAFETY_SUMMARY", "GUARD_OPTIONS", "calibration_findings", "guard_findings"]

#: the suites' option ``guard``: the battery guard the missions fly ([mission] guard), or both
GUARD_OPTIONS = ("risk", "reserve", "both")
ENERGY_OPTIONS = ("off", "fixed", "aware")
#: what a ``guard=both`` row keeps of the fixed reserve's mission, as ``reserve_<metric>``
RESERVE_METRICS = ("weight", "arrived", "battery_out", "route_cut", "collided", "remaining_time_s", "n_tasks",
                   "p_home_first", "cpu_s")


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
    stated = [p["p_home"] for p in plans if p.get("valid") and p.get("p_home") is not None]
    n_lopp = sum(1 + leg["path_replans"] for leg in legs)
    hits = int(rec.get("collisions") or 0)
    battery_out = (bool(rec["battery_out"]) if "battery_out" in rec
                   else "battery exhausted" in (rec.get("aborted_reason") or ""))
    over = sum(1 for leg in legs if _kinematic_violation(leg) > 1e-9)
    energy = rec.get("energy")  # a mission on a battery in Wh (issue 28): no time budget
    mission_time = (rec["time_budget_s"] - rec["remaining_time_s"] if energy is None
                    else energy.get("mission_time_s"))
    land = rec["min_land_clearance_m"] if "min_land_clearance_m" in rec else _leg_min(legs, "min_land_clearance_m")
    obstacle = (rec["min_obstacle_clearance_m"] if "min_obstacle_clearance_m" in rec
                else _leg_min(legs, "min_obstacle_clearance_m"))
    return {
        "status": "valid" if rec["success"] else "violating",  # planners.base.Status: a mission that failed broke a constraint
        "success": bool(rec["success"]),
        "arrived": bool(rec["arrived"]),
        "aborted": bool(rec.get("route_cut", rec.get("aborted_reason"))),
        "route_cut": bool(rec.get("route_cut", False)),
        "battery_out": battery_out,
        "remaining_time_s": rec["remaining_time_s"],
        "mission_time_s": mission_time,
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
        "guard": (rec.get("guard") or {}).get("kind", "reserve"),
        "p_home_first": stated[0] if stated else None,
        "p_home_min": min(stated) if stated else None,
        "cpu_route_s": rec["cpu_route_s"],
        "cpu_path_s": rec["cpu_path_s"],
        "cpu_guard_s": rec.get("cpu_guard_s", 0.0),
        "cpu_per_tomp_s": rec["cpu_route_s"] / max(len(plans), 1),
        "cpu_per_lopp_s": rec["cpu_path_s"] / max(n_lopp, 1),
        "cpu_s": rec["cpu_route_s"] + rec["cpu_path_s"] + rec.get("cpu_guard_s", 0.0),
        "message": (rec.get("failure") or rec.get("route_cut_reason") or rec.get("aborted_reason") or "")[:200],
        **({} if energy is None else {"energy_used_wh": energy.get("used_wh"),
                                      "energy_left_wh": energy.get("remaining_wh")}),
    }


def run_mission_row(scenario, spec: str, seed: int, keep_legs: bool = True) -> dict:
    """Run one mission and return its metrics, with the P_home each valid
    route plan stated (for the calibration) and, with ``keep_legs``, the
    per-leg times (for the Fig. 15 plot) and the Table 2 text under ``extra``."""
    from mission.report import table2
    from mission.synchron import run_mission

    route, path = split_spec(spec)
    rec = run_mission(scenario, route, path, seed=seed).to_dict()
    row = mission_metrics(rec)
    row["extra"] = {"p_home": [p["p_home"] for p in rec["route_plans"]
                               if p.get("valid") and p.get("p_home") is not None]}
    if keep_legs:
        row["extra"] |= {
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
                    "budget": "the missions' time budget, s",
                    "guard": "risk | reserve | both: the battery guard (both: each mission flown with each)",
                    "energy": "off | fixed | aware: a battery of the budget's energy at the cruise speed (issue 28)",
                    "speed_min": "energy=aware: the slowest through-water speed, m/s"}

    def check_planner(self, spec: str) -> None:
        check_mission_spec(spec)

    def energy_tables(self, scenario) -> dict:
        """Option ``energy`` (issue 28): ``off`` (default: the time budget), ``fixed``
        (a battery of the time budget's energy at the cruise speed,
        ``vehicle.battery_wh = P(V) budget / 3600``, the speed fixed: the same
        mission counted in Wh) or ``aware`` (that battery, the speed a decision
        in [``speed_min``, V] (option, default 0.8 m/s) and the objective the
        energy); the scenario overrides it makes (a battery flies the reserve
        guard: the risk guard's P_home is on time)."""
        mode, v_min = self._energy_mode()
        if mode == "off":
            return {}
        v = scenario.vehicle()
        battery = float(v.energy.power_w(v.speed)) * float(scenario.config["mission"]["time_budget_s"]) / 3600.0
        tables = {"vehicle": {"battery_wh": battery}, "mission": {"guard": "reserve"}}
        if mode == "aware":
            tables["vehicle"]["speed_range"] = [min(v_min, v.speed), v.speed]
            tables["planners"] = {"objective": "energy"}
        return tables

    def _energy_mode(self) -> tuple[str, float]:
        """The options ``energy`` and ``speed_min``, checked (a battery takes the reserve guard)."""
        mode = self.option("energy", "off", str)
        if mode not in ENERGY_OPTIONS:
            raise SuiteInputError(f"--option energy: must be one of {', '.join(ENERGY_OPTIONS)}, got {mode!r}")
        v_min = self.option("speed_min", 0.8, float, 1e-3, 50.0)
        if mode != "off" and self.default_guard() in ("risk", "both"):
            raise SuiteInputError(f"--option guard: a battery (energy={mode}) takes the reserve guard (the risk "
                                  "guard's P_home is on time)")
        return mode, v_min

    def cases(self) -> list[Case]:
        from models.scenario.schema import SCHEMA

        quick = self.options.quick
        self._energy_mode()  # bad energy options fail before any mission
        n = self.option("missions", self.quick_missions if quick else self.n_missions, int, 0, MAX_CASES)
        first = self.option("first_seed", 0, int, 0, 2 ** 32 - 1)
        wp, tb = SCHEMA["network"]["waypoints"], SCHEMA["mission"]["time_budget_s"]
        lo, hi = self.option("waypoints", self.quick_waypoint_range if quick else self.waypoint_range, _int_range,
                             wp.lo, wp.hi)
        budget = self.option("budget", self.quick_mission_budget_s if quick else self.mission_budget_s, float,
                             tb.lo, tb.hi)
        if lo > hi:
            raise SuiteInputError(f"--option waypoints: needs lo-hi with lo <= hi, got {lo}-{hi}")
        self.default_guard()
        rng = np.random.default_rng(np.random.SeedSequence([2016, 14]))
        sizes = rng.integers(lo, hi + 1, size=first + n)[first:]
        return [Case(f"{self.case_prefix}-{k}", {"seed": k, "waypoints": int(w), "budget": budget}, float(w), i)
                for i, (k, w) in enumerate(zip(range(first, first + n), sizes))]

    def scenario_tables(self) -> dict:
        """The overrides of this family's scenarios: ``tables``, and with ``--quick`` ``quick_tables`` on top."""
        extra = self.quick_tables if self.options.quick else {}
        return {t: {**self.tables.get(t, {}), **extra.get(t, {})} for t in {**self.tables, **extra}}

    def default_guard(self) -> str | None:
        """The option ``guard`` (risk, reserve or both), or None (the scenario's)."""
        guard = self.option("guard", None, str)
        if guard is not None and guard not in GUARD_OPTIONS:
            raise SuiteInputError(f"--option guard: must be one of {', '.join(GUARD_OPTIONS)}, got {guard!r}")
        return guard

    def run_budget_s(self) -> float:
        """A mission's wall budget; twice that with ``guard=both`` (two missions a run)."""
        return super().run_budget_s() * (2 if self.default_guard() == "both" else 1)

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        guard = self.default_guard()
        if guard != "both":
            return self._mission(case, planner, seed, guard)
        row = self._mission(case, planner, seed, "risk")
        other = self._mission(case, planner, seed, "reserve")
        row |= {f"reserve_{k}": other.get(k) for k in RESERVE_METRICS}
        row["weight_given_up"] = float(other["weight"]) - float(row["weight"])
        row["extra"]["reserve_p_home"] = other["extra"]["p_home"]
        return row

    def _mission(self, case: Case, planner: str, seed: int, guard: str | None) -> dict:
        """One mission of the case with the battery guard ``guard`` (None: the scenario's)."""
        p = case.params
        tables = self.scenario_tables()
        if guard is not None:
            tables["mission"] = {**tables.get("mission", {}), "guard": guard}
        scen = mission_scenario(p["seed"], p["waypoints"], p["budget"], self.options.quick, **tables)
        for table, values in self.energy_tables(scen).items():
            scen.config[table].update(values)
        return run_mission_row(scen, planner, seed=p["seed"] * 1000 + seed % 1000, keep_legs=False)

    def findings(self, report) -> list[str]:
        """The calibration of the stated P_home and, with both guards, the weight given up (markdown)."""
        return calibration_findings(report) + guard_findings(report)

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
        figs = [box_figure(panels, Path(out_dir) / self.figure_name,
                           title=f"{len(report.cases)} seeded missions ({self.name})")]
        return figs + calibration_figures(report, out_dir, self.name)


# ----------------------------------------------------------------------- what the stated P_home was worth


def _calibration_points(report, planner: str, prefix: str = "") -> tuple[list, list]:
    """(P_home stated by each valid route plan, whether its mission got home) over a planner's runs
    (``prefix`` "reserve_": the fixed reserve's missions of ``guard=both``)."""
    predicted, observed = [], []
    for r in report.for_planner(planner):
        ps = (r.get("extra") or {}).get(f"{prefix}p_home") or []
        home = bool(r.get(f"{prefix}arrived"))
        predicted += [float(p) for p in ps]
        observed += [home] * len(ps)
    return predicted, observed


def _calibrated(report) -> list:
    """(label, planner, prefix) of every set of missions whose plans stated P_home."""
    out = []
    for pl in report.planners:
        rows = report.for_planner(pl)
        for prefix in ("", "reserve_"):
            if _calibration_points(report, pl, prefix)[0]:
                guards = {r.get(f"{prefix}guard", "reserve" if prefix else None) for r in rows} - {None}
                out.append((f"{pl} ({', '.join(sorted(guards)) or '?'} guard)", pl, prefix))
    return out


def calibration_findings(report) -> list[str]:
    """Per planner (and guard): the valid route plans binned by their stated
    P_home against the share of them whose mission got home
    (:func:`comparisons.calibration.calibration_table`; bins of 30 plans or
    more judged within 2 points)."""
    from comparisons.calibration import calibration_table

    out = []
    for label, pl, prefix in _calibrated(report):
        predicted, observed = _calibration_points(report, pl, prefix)
        rows = calibration_table(predicted, observed)
        judged = [r for r in rows if r["within"] is not None]
        verdict = (f"{sum(r['within'] for r in judged)} of {len(judged)} bins with 30 plans or more within 2 points"
                   if judged else "no bin holds 30 plans yet")
        out += [f"### Calibration of P_home: `{label}`", "",
                f"{len(predicted)} route plans of {len(report.for_planner(pl))} missions, each plan's stated "
                f"P_home against whether its mission got home; {verdict}.", "",
                "| P_home bin | plans | mean predicted | observed | 95 % interval | within 2 points |",
                "|---|---|---|---|---|---|"]
        out += [f"| [{r['lo']:g}, {r['hi']:g}{']' if r['hi'] == 1.0 else ')'} | {r['n']} | {r['mean_predicted']:.5f} "
                f"| {r['observed']:.4f} | {r['low']:.4f}-{r['high']:.4f} | "
                f"{'-' if r['within'] is None else ('yes' if r['within'] else 'NO')} |" for r in rows]
        out.append("")
    return out


def calibration_figures(report, out_dir, name: str) -> list:
    """One reliability diagram per planner and guard whose plans stated P_home (``calibration[-k].png``)."""
    from comparisons.calibration import calibration_figure, calibration_table

    figs = []
    sets = _calibrated(report)
    for k, (label, pl, prefix) in enumerate(sets, start=1):
        predicted, observed = _calibration_points(report, pl, prefix)
        stem = "calibration" if len(sets) == 1 else f"calibration-{k}"
        figs.append(calibration_figure(calibration_table(predicted, observed), Path(out_dir) / f"{stem}.png",
                                       title=f"P_home of {len(predicted)} route plans ({name}, {label})"))
    return figs


def guard_findings(report) -> list[str]:
    """Per planner flown with ``guard=both``: the weight medians, the weight
    the risk guard gave up against the fixed reserve on the same missions
    (the median and mean of the paired differences reserve - risk) and both
    guards' arrivals and out-of-battery counts."""
    out = []
    for pl in report.planners:
        rows = [r for r in report.for_planner(pl) if r.get("weight_given_up") is not None]
        if not rows:
            continue
        risk = np.array([float(r.get("weight") or 0.0) for r in rows])
        reserve = np.array([float(r.get("reserve_weight") or 0.0) for r in rows])
        diff = reserve - risk

        def count(m):
            return sum(bool(r.get(m)) for r in rows)

        out += [f"### Weight given up against the fixed reserve: `{pl}`", "",
                f"On the same {len(rows)} missions (world and seed): weight median {np.median(risk):g} with the risk "
                f"guard, {np.median(reserve):g} with the fixed reserve; given up (reserve - risk) median "
                f"{np.median(diff):g}, mean {diff.mean():.2f}; the risk guard collected less in "
                f"{int((diff > 0).sum())}, more in {int((diff < 0).sum())}. Arrived {count('arrived')} vs "
                f"{count('reserve_arrived')}; out of battery {count('battery_out')} vs {count('reserve_battery_out')}.",
                ""]
    return out
