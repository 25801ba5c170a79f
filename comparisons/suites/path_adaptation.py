"""``path-adaptation``: on-line re-planning of one leg as the world changes
(the paper's Fig. 3 and Fig. 7-10 (b)), against planning it once (Fig. 8 (a)).

Each case is one 2.9 km leg across the paper's 3.5 km LOP-P area in an
evolving Lamb-vortex current that takes a random-walk step every 300 s, half
of them with static and drifting obstacles. The vehicle flies the leg in the
truth twice with the same path planner: *on-line*, where LOP-P re-plans from
the vehicle's position at every current update, warm-started from the old
path, and keeps the new path only if it is valid and better; and *off-line*,
where the first plan is flown to the end. The current the planner sees after
an update is the true field at that moment (no observation noise), frozen
until the next update, so the gain measures the re-planning itself.

Metrics: flown time on-line and off-line (s), ``gain`` = off-line / on-line,
re-plans made and kept, collisions in the truth. ``adaptation_CASE.png``
draws the on-line leg at each update over the current map of that moment.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from comparisons.suites import MAX_CASES, Case, Suite, register_suite

__all__ = ["PathAdaptation", "adaptation_scenario"]

_UPDATE_S = 300.0


def adaptation_scenario(seed: int, path_spec: str, budget_s: float, obstacles: bool, replan: bool):
    """The one-leg scenario of a case (deterministic in ``seed``)."""
    from models.scenario import load_scenario

    rng = np.random.default_rng(np.random.SeedSequence([seed, 707]))
    y0, y1 = rng.uniform(600, 2900, 2)
    text = f"""
base = "none"
seed = {seed}
[area]
x = [0, 3500]
y = [0, 3500]
depth = [0, 100]
[current]
kind = "lamb"
n_vortices = [3, 6]
radius_range = [200, 800]
max_speed = 1.5
evolve = true
update_rate = {3600.0 / _UPDATE_S}
centre_step_m = 150
radius_step_m = 30
strength_step = 0.15
[random_obstacles]
count = {6 if obstacles else 0}
moving_fraction = 0.5
radius_range = [60, 140]
keep_clear_m = 250
[network]
positions = [[300, {y0:.1f}, 10], [3200, {y1:.1f}, 10]]
[mission]
time_budget_s = 7200
observation_noise = 0.0
[planners]
route = "greedy"
path = "{path_spec}"
path_budget_s = {budget_s}
replan_every_s = {_UPDATE_S if replan else 1e6}
"""
    return load_scenario(text=text)


def _fly(seed, spec, budget_s, obstacles, replan):
    from mission.synchron import run_mission

    rec = run_mission(adaptation_scenario(seed, spec, budget_s, obstacles, replan), seed=seed)
    return rec, rec.to_dict()["legs"][0] if rec.legs else None


@register_suite
class PathAdaptation(Suite):
    name = "path-adaptation"
    kind = "path"
    description = ("One leg through an evolving current (updates every 300 s) and drifting obstacles: "
                   "re-planned on-line at each update (Fig. 3, Fig. 7-10 b) vs planned once (Fig. 8 a).")
    default_planners = ("firefly", "firefly>casadi")
    quick_planners = ("firefly:fireflies=30,iterations=30",)
    runs = 2
    budget_s = 3.0
    quick_runs = 1
    quick_budget_s = 1.0
    quality = "t_online_s"
    higher_is_better = False
    metrics = ("t_online_s", "t_offline_s", "gain", "replans", "replans_kept", "collisions_online",
               "collisions_offline")
    reference_label = ""
    n_cases = 6
    quick_cases = 2
    options_read = {"cases": "how many seeded legs"}
    figure_cases = 3

    def cases(self) -> list[Case]:
        n = self.option("cases", self.quick_cases if self.options.quick else self.n_cases, int, 0, MAX_CASES)
        return [Case(f"leg-{k}" + ("-obstacles" if k % 2 else ""), {"seed": k, "obstacles": bool(k % 2)}, None, k)
                for k in range(n)]

    def run(self, case: Case, planner: str, *, seed: int, budget_s: float) -> dict:
        p = case.params
        s = p["seed"] * 1000 + seed % 1000
        on_rec, on = _fly(s, planner, budget_s, p["obstacles"], True)
        _, off = _fly(s, planner, budget_s, p["obstacles"], False)
        ok = on is not None and off is not None and on_rec.arrived
        row = {
            "status": "valid" if ok and on["collisions"] == 0 else "violating",
            "success": bool(ok and on["collisions"] == 0),
            "t_online_s": on["t_path_s"] if on else None,
            "t_offline_s": off["t_path_s"] if off else None,
            "gain": (off["t_path_s"] / on["t_path_s"]) if ok else None,
            "replans": on["path_replans"] if on else 0,
            "replans_kept": on["path_replans_kept"] if on else 0,
            "collisions_online": on["collisions"] if on else None,
            "collisions_offline": off["collisions"] if off else None,
            "cpu_s": on_rec.cpu_path_s,
            "message": (on_rec.failure or on_rec.route_cut_reason or "")[:200],
        }
        if on is not None and case.index < self.figure_cases:
            row["extra"] = {"seed": s, "plans": on["plans"], "flown": on["path"]}
        return row

    def figures(self, report, out_dir) -> list:
        """Fig. 7-10 (b): the on-line leg at each current update."""
        from mission.report import plot_leg_adaptation
        from models.ocean import FrozenField

        made = []
        if not report.planners:
            return made
        pl = report.planners[0]
        for r in report.for_planner(pl):
            ex = r.get("extra") or {}
            if not ex.get("plans") or r["run"] != 0:
                continue
            case = report.case(r["case"])
            scen = adaptation_scenario(ex["seed"], pl, 1.0, case.params["obstacles"], True)
            truth = scen.current()
            snaps = [(p["t_s"], FrozenField(truth, p["t_s"]), np.asarray(p["path"]), p["kept_new"])
                     for p in ex["plans"]]
            rec = {"legs": [{"edge": [1, 2]}]}
            out = plot_leg_adaptation(rec, {0: snaps}, scen, Path(out_dir) / f"adaptation_{r['case']}.png", leg=0)
            if out:
                made.append(out)
        return made
