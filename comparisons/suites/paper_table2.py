"""``paper-table2``: the ten experiments of the paper's section 4.3.

Ten seeded missions of the default scenario (50 waypoints, 30 tasks on edges,
10 800 s, evolving currents, static and moving obstacles), each run with every
planner pair (``ROUTE+PATH``). The report gives arrivals, remaining time at
arrival (the paper: all ten arrived with 11.7 to 976 s left), weight, the
number of re-plans and the CPU per TOM-P and LOP-P call (the paper: about
20 s and 40 s); ``table2/`` holds each mission's Table 2 as text and
``fig15_time_management.png`` the paper's Fig. 15.
"""
from __future__ import annotations

from pathlib import Path

from comparisons.suites import Case, Suite, register_suite
from comparisons.suites.mission_common import (
    check_mission_spec,
    mission_scenario,
    run_mission_row,
)

__all__ = ["PaperTable2"]


@register_suite
class PaperTable2(Suite):
    name = "paper-table2"
    kind = "mission"
    description = ("The paper's ten missions (section 4.3, Table 2, Fig. 15): 50 waypoints, 10 800 s; "
                   "arrivals, remaining time, weight, re-plans, CPU per TOM-P / LOP-P call.")
    default_planners = ("aco+firefly", "aco+firefly>casadi")
    quick_planners = ("greedy+straight",)
    runs = 1
    budget_s = 300.0
    quick_runs = 1
    quick_budget_s = 120.0
    quality = "weight"
    higher_is_better = True
    metrics = ("arrived", "remaining_time_s", "weight", "n_tasks", "n_replans", "cpu_per_tomp_s",
               "cpu_per_lopp_s", "collisions")
    reference_label = ""
    n_missions = 10
    quick_missions = 2

    def check_planner(self, spec: str) -> None:
        check_mission_spec(spec)

    def cases(self) -> list[Case]:
        n = self.quick_missions if self.options.quick else self.n_missions
        w = 10 if self.options.quick else 50
        budget = 6000.0 if self.options.quick else 10800.0
        return [Case(f"experiment-{k + 1}", {"seed": k + 1, "waypoints": w, "budget": budget}, None, k)
                for k in range(n)]

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        p = case.params
        scen = mission_scenario(p["seed"], p["waypoints"], p["budget"], self.options.quick)
        return run_mission_row(scen, planner, seed=p["seed"])

    def figures(self, report, out_dir) -> list:
        """Fig. 15 per planner pair, and each mission's Table 2 as text."""
        from mission.io import atomic_write_text
        from mission.report import plot_time_management

        out = Path(out_dir)
        made = []
        for k, pl in enumerate(report.planners):
            rows = [r for r in report.for_planner(pl) if (r.get("extra") or {}).get("legs")]
            if not rows:
                continue
            recs = [{"legs": r["extra"]["legs"], "time_budget_s": r["extra"]["time_budget_s"]} for r in rows]
            safe = pl.replace(">", "-").replace("+", "_").replace(":", "_").replace(",", "_")
            made.append(plot_time_management(recs, out / f"fig15_time_management_{safe}.png",
                                             labels=[r["case"] for r in rows]))
            text = "\n\n".join(f"## {r['case']} ({pl})\n{r['extra']['table2']}" for r in rows)
            atomic_write_text(out / "table2" / f"{safe}.txt", text + "\n")
        return made
