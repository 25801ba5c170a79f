"""What the re-plan rule's tolerance does: the mission-montecarlo missions flown under several tolerances.

    PYTHONPATH=. python scripts/replan_rule_sweep.py [--missions 20] [--workers 2] [--rules 0:0,0.02:0,...]
                                                     [--out rows.json]

Each rule ``SHARE:SECONDS`` sets ``[mission] overrun_tolerance = SHARE`` and
``overrun_tolerance_s = SECONDS`` (TOM-P re-plans after a leg that took T_path
> T_eps (1 + SHARE) + SECONDS) on the cases of ``synchron compare
mission-montecarlo`` (the same seeds, waypoint counts and budget; aco+firefly on
their work budgets: deterministic; rule 0:0 is the suite's own run of the same commit).
Prints per rule: arrivals, collisions, route cuts, re-plans after an overrun (of the route re-plans), the median and
range of weight and of the time left, the summed CPU time, and against the
first rule, mission by mission: how many collected more / less weight, and
the mean change of weight and of the time left. ``--out`` also writes every
mission's metrics (JSON).
"""
from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _fly(args) -> dict:
    """One mission of the suite's case ``params`` under the rule (share, seconds)."""
    from comparisons.suites.mission_common import (
        mission_metrics,
        mission_scenario,
        split_spec,
    )
    from mission.synchron import run_mission

    params, job_seed, (share, seconds), spec = args
    scen = mission_scenario(params["seed"], params["waypoints"], params["budget"],
                            mission={"overrun_tolerance": share, "overrun_tolerance_s": seconds})
    route, path = split_spec(spec)
    # the suite's mission seed (SeededMissions.run)
    rec = run_mission(scen, route, path, seed=params["seed"] * 1000 + job_seed % 1000).to_dict()
    row = mission_metrics(rec)
    row["overrun_replans"] = sum(leg.get("replan_reason") == "overrun" for leg in rec["legs"])
    return row


def _line(rule, rows: list[dict]) -> str:
    def med(key):
        v = np.array([r[key] for r in rows], float)
        return f"{np.median(v):7.1f} [{v.min():.0f}, {v.max():.0f}]"

    return (f"{rule[0]:>6g} {rule[1]:>6g}  {sum(r['arrived'] for r in rows):>3}/{len(rows):<3} "
            f"{sum(r['collided'] for r in rows):>5} {sum(r['route_cut'] for r in rows):>4} "
            f"{sum(r['overrun_replans'] for r in rows):>4}/{sum(r['n_replans'] for r in rows):<4} "
            f"{med('weight'):>18} {med('remaining_time_s'):>22} {sum(r['cpu_s'] for r in rows):>8.1f}")


def _paired(rows: list[dict], first: list[dict]) -> str:
    """Mission by mission against the first rule: more / less weight, mean changes of weight and time left."""
    dw = np.array([r["weight"] - f["weight"] for r, f in zip(rows, first)], float)
    dt = np.array([r["remaining_time_s"] - f["remaining_time_s"] for r, f in zip(rows, first)], float)
    return f"{int((dw > 0).sum()):>4} {int((dw < 0).sum()):>4} {dw.mean():>+8.2f} {dt.mean():>+9.1f}"


def main(argv=None) -> int:
    from comparisons.runner import plan_jobs
    from comparisons.suites import SuiteOptions
    from comparisons.suites.mission_montecarlo import MissionMonteCarlo

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--planners", default="aco+firefly")
    ap.add_argument("--rules", default="0:0,0.01:0,0.02:0,0.05:0,0:20",
                    help="SHARE:SECONDS, separated by commas")
    ap.add_argument("--out", help="also write every mission's metrics here (JSON)")
    args = ap.parse_args(argv)
    rules = [tuple(float(v) for v in r.split(":")) for r in args.rules.split(",")]
    suite = MissionMonteCarlo(SuiteOptions(extra={"missions": str(args.missions)}))
    cases = suite.cases()
    seeds = [j.seed for j in plan_jobs(suite, cases, [args.planners], 1, 0, suite.budget_s)]
    jobs = [(c.params, seed, rule, args.planners) for rule in rules for c, seed in zip(cases, seeds)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(_fly, jobs))
    per_rule = [rows[k * len(cases):(k + 1) * len(cases)] for k in range(len(rules))]
    print(f"{len(cases)} mission-montecarlo missions ({args.planners}) per rule; the last columns against rule "
          f"{rules[0][0]:g}:{rules[0][1]:g}, mission by mission")
    print(f"{'share':>6} {'s':>6}  {'arrived':<7} {'coll.':>5} {'cuts':>4} {'over/replans':<9} "
          f"{'weight median [min, max]':>24} {'time left s median [min, max]':>28} {'CPU s':>8} "
          f"{'more':>4} {'less':>4} {'mean dW':>8} {'mean dT s':>9}")
    for rule, mine in zip(rules, per_rule):
        print(_line(rule, mine) + " " + _paired(mine, per_rule[0]))
    if args.out:
        import json

        Path(args.out).write_text(json.dumps([{"rule": list(r), "rows": m} for r, m in zip(rules, per_rule)],
                                             default=str, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
