"""``path-vortex`` (and ``path-vortex-coast``): legs across seeded Lamb-vortex
fields with uncertain static obstacles (one on the straight line), the
paper's 3.5 km x 3.5 km LOP-P area (Fig. 7-11).

Metric: travel time / the ``reference`` planner's time (near-exact time
optimum on a fine lattice, polished; computed once per case and cached in
the store; its discretisation bound ``info["bound_rel"]`` is kept with it).
A run succeeds when its path is valid (violation 0: clear of obstacles
with their uncertainty, of the coast, within the vehicle's limits).

Figures: each planner's best valid path of the first ``MAP_CASES`` cases
(and the reference's) over the current map (``paths_CASE.png``, Fig. 7-10
style), and, for planners that report the population's kinematics in
``info["population_stats"]`` (firefly), per-iteration box plots against the
vehicle's limits (``kinematics_PLANNER.png``, Fig. 11).
"""
from __future__ import annotations

import math

from comparisons.cases import coast_terrain, vortex_problem
from comparisons.suites import MAX_CASES, Case, Suite, cached_problem, register_suite
from comparisons.suites.common import (
    path_extra,
    path_metrics,
    record_population_stats,
    thin,
)

__all__ = ["PathVortex", "PathVortexCoast", "MAP_CASES"]

#: cases whose paths are kept for the map figures
MAP_CASES = 3


@register_suite
class PathVortex(Suite):
    name = "path-vortex"
    kind = "path"
    description = ("Legs across seeded Lamb-vortex current fields (3-6 vortices, up to 2 m/s) with uncertain "
                   "static obstacles, one on the straight line, over the paper's 3.5 km LOP-P area. "
                   "Metric: travel time / the near-exact reference time; success = valid path.")
    default_planners = ("straight", "firefly", "firefly>casadi", "ompl:planner=InformedRRTstar",
                        "ompl:planner=BITstar")
    quick_planners = ("straight", "firefly")
    runs = 5
    budget_s = 10.0
    quick_runs = 2
    quick_budget_s = 2.0
    n_cases = 20
    quick_cases = 2
    options_read = {"cases": "how many seeded legs"}
    coast = False
    quality = "travel_time_s"
    higher_is_better = False
    metrics = ("travel_time_s", "length_m", "violation", "cost")
    ratio_label = "travel time / reference time"
    reference_label = "reference planner (lattice + polish)"
    reference_spec = "reference"
    reference_budget_s = 120.0
    quick_reference_budget_s = 30.0

    def cases(self) -> list[Case]:
        n = self.option("cases", self.quick_cases if self.options.quick else self.n_cases, int, 0, MAX_CASES)
        tag = "-coast" if self.coast else ""
        return [Case(f"vortex{tag}-{s}", {"seed": s, "coast": self.coast}, None, i) for i, s in enumerate(range(n))]

    def problem(self, case: Case):
        p = case.params
        return cached_problem((self.name, case.name),
                              lambda: vortex_problem(p["seed"], terrain=coast_terrain() if p["coast"] else None))

    def reference(self, case: Case, *, seed: int, budget_s: float) -> dict:
        from planners.registry import make

        prob = self.problem(case)
        res = make(self.kind, self.reference_spec).plan(prob, self.budget(budget_s), seed=seed)
        m = path_metrics(res, prob)
        out = {"value": m["travel_time_s"], "status": m["status"], "valid": m["valid"],
               "violation": m["violation"], "cpu_s": m["cpu_s"], "wall_s": m["wall_s"],
               "message": m["message"], "planner_spec": res.planner}
        out.update({k: v for k, v in m.items() if k.startswith("info_")})  # e.g. info_bound_rel
        out["extra"] = {"samples": thin(res.samples)} if res.samples is not None else {}
        return out

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        from planners.registry import make

        prob = self.problem(case)
        fig11 = case.index == 0  # the population's kinematics (Fig. 11) on the first case only
        built = make(self.kind, planner)
        if fig11:
            record_population_stats(built)
        res = built.plan(prob, self.budget(budget_s), seed=seed)
        m = path_metrics(res, prob)
        m["extra"].update(path_extra(res, samples=case.index < MAP_CASES, kinematics=fig11))
        return m

    def figures(self, report, out_dir) -> list:
        return path_figures(self, report, out_dir)


@register_suite
class PathVortexCoast(PathVortex):
    name = "path-vortex-coast"
    description = ("path-vortex with a coast: a southern shore and a headland from the north across the "
                   "area (land and its clearance are violations).")
    coast = True


# =========================================================================== figures (also for other path suites)


def _best_runs(report, case_name: str) -> list:
    """Each planner's best valid run on a case (lowest travel time), else its lowest-cost run."""
    best = []
    for p in report.planners:
        rows = [r for r in report.rows if r["case"] == case_name and r["planner"] == p
                and (r.get("extra") or {}).get("samples")]
        if not rows:
            continue
        valid = [r for r in rows if r.get("success")]
        pool = valid or rows
        key = (lambda r: r.get("travel_time_s") or math.inf) if valid else (lambda r: r.get("cost") or math.inf)
        best.append(min(pool, key=key))
    return best


def path_figures(suite, report, out_dir) -> list:
    """Paths over the current map for the first cases, and Fig. 11 kinematics."""
    from pathlib import Path

    from comparisons import plots

    out = Path(out_dir)
    figs = []
    for case in report.cases[:MAP_CASES]:
        prob = suite.problem(case)
        paths = []
        ref = report.references.get(case.name)
        ref_samples = ((ref or {}).get("extra") or {}).get("samples")
        if ref_samples:
            paths.append({"label": f"reference {_t(ref.get('value'))}", "samples": ref_samples, "colour": "k",
                          "lw": 2.4, "ls": "--"})
        for i, r in enumerate(_best_runs(report, case.name)):
            tag = _t(r.get("travel_time_s")) if r.get("success") else f"invalid, violation {r.get('violation') or 0:.3g}"
            paths.append({"label": f"{r['planner']} {tag}", "samples": r["extra"]["samples"],
                          "colour": plots.colour(report.planners.index(r["planner"]) + 1),
                          "ls": "-" if r.get("success") else ":"})
        if paths:
            figs.append(plots.path_map_figure(prob, paths, out / f"paths_{case.name}.png",
                                              title=f"{suite.name} {case.name}: best run of each planner"))
    if report.cases:
        case0 = report.cases[0]
        prob = suite.problem(case0)
        v = prob.vehicle
        limits = {"yaw_rate_deg_s": (-math.degrees(v.max_yaw_rate), math.degrees(v.max_yaw_rate)),
                  "pitch_deg": (-math.degrees(v.max_pitch), math.degrees(v.max_pitch)),
                  "surge_m_s": (0.0, v.speed), "sway_m_s": (-v.speed, v.speed), "yaw_deg": None}
        labels = {"yaw_rate_deg_s": "yaw rate (deg/s)", "pitch_deg": "pitch theta (deg)",
                  "surge_m_s": "surge (m/s)", "sway_m_s": "sway (m/s)", "yaw_deg": "yaw psi (deg)"}
        for p in report.planners:
            rows = [r for r in report.rows if r["case"] == case0.name and r["planner"] == p
                    and (r.get("extra") or {}).get("kinematics")]
            if not rows:
                continue
            k = dict(min(rows, key=lambda r: r["run"])["extra"]["kinematics"])
            its = k.pop("_iterations", None)
            order = [n for n in ("yaw_deg", "pitch_deg", "sway_m_s", "surge_m_s", "yaw_rate_deg_s") if n in k]
            safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in p)
            figs.append(plots.kinematics_figure({n: k[n] for n in order}, limits, out / f"kinematics_{safe}.png",
                                                title=f"{p} on {case0.name}: path population per iteration "
                                                      "(boxes: quartiles, whiskers 5-95 %, x: mean; red: limits)",
                                                labels=labels, iterations=its))
    return figs


def _t(v) -> str:
    return f"{v:.0f} s" if isinstance(v, (int, float)) and math.isfinite(v) else "-"
