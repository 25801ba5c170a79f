"""``mission-montecarlo``: N seeded missions end to end (the paper's Fig. 14).

Each case is one seed of the embedded default scenario (Gulf St Vincent,
10 800 s) with its own random network, current, obstacles; the number of
waypoints is drawn uniformly in 20-50 per case, as in the paper's Monte Carlo
runs. Metrics: arrivals, aborts, remaining time, weight, tasks, distance,
mission time, CPU (TOM-P, LOP-P), number of re-plans, collisions in the truth.
There is no reference: the suite compares planner pairs (``ROUTE+PATH``).

Options (``--option key=value``): ``missions`` (number of cases, default 20;
the paper ran 200), ``waypoints`` (``lo-hi``), ``budget`` (s).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from comparisons.suites import Case, Suite, register_suite
from comparisons.suites.mission_common import check_mission_spec, run_mission_row

__all__ = ["MissionMonteCarlo", "mission_scenario"]


def mission_scenario(seed: int, n_waypoints: int, budget_s: float, quick: bool = False):
    """The default scenario re-seeded, with ``n_waypoints`` waypoints and a budget."""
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
    return s


@register_suite
class MissionMonteCarlo(Suite):
    name = "mission-montecarlo"
    kind = "mission"
    description = ("Seeded missions of the default scenario with 20-50 waypoints (the paper's Fig. 14): "
                   "arrivals, weight, tasks, distance, time, CPU, re-plans.")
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
    reference_label = ""
    n_missions = 20
    quick_missions = 2

    def check_planner(self, spec: str) -> None:
        check_mission_spec(spec)

    def cases(self) -> list[Case]:
        ex = self.options.extra
        n = int(ex.get("missions", self.quick_missions if self.options.quick else self.n_missions))
        lo, _, hi = str(ex.get("waypoints", "8-12" if self.options.quick else "20-50")).partition("-")
        budget = float(ex.get("budget", 6000.0 if self.options.quick else 10800.0))
        rng = np.random.default_rng(np.random.SeedSequence([2016, 14]))
        sizes = rng.integers(int(lo), int(hi or lo) + 1, size=n)
        return [Case(f"mc-{k}", {"seed": k, "waypoints": int(w), "budget": budget}, float(w), k)
                for k, w in enumerate(sizes)]

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        p = case.params
        scen = mission_scenario(p["seed"], p["waypoints"], p["budget"], self.options.quick)
        return run_mission_row(scen, planner, seed=p["seed"] * 1000 + seed % 1000, keep_legs=False)

    def figures(self, report, out_dir) -> list:
        """Fig. 14: the distributions of weight, tasks, time, distance, CPU and cost."""
        from comparisons.plots import box_figure

        panels = []
        for metric, label in (("weight", "weight collected"), ("n_tasks", "tasks done"),
                              ("mission_time_s", "mission time (s)"), ("distance_km", "distance (km)"),
                              ("cpu_s", "CPU per mission (s)"), ("mission_cost", "mission cost (eq. 17)")):
            groups = {pl: [v for v in report.values(pl, metric, successful=False) if v is not None]
                      for pl in report.planners}
            panels.append({"groups": groups, "ylabel": label, "title": label})
        return [box_figure(panels, Path(out_dir) / "fig14_montecarlo.png",
                           title=f"{len(report.cases)} seeded missions")]
