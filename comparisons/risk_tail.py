"""How well P_home's fitted tail holds: K-member estimates against a large ensemble of the same model.

For each seeded mission world (the ``mission-montecarlo`` or ``mission-stress`` family) and each
plan time, TOM-P plans a route in the belief measured then; a ``--big``-member ensemble of the
belief's error model (:class:`models.uncertainty.Uncertainty`) times it (the reference
distribution of the route's time), and ``--draws`` independent ``--members``-member ensembles
estimate its (1 - risk) quantile with :meth:`mission.risk.EnsembleLegTimes.home`. Printed per
case: the route, the reference's spread and skew, and how often the reference exceeds the
estimated quantile (ideally ``risk``): the mean over the draws and their 90th percentile, for the
estimator as it is and for the t tail with other degrees of freedom (``--dof``).

    python -m comparisons.risk_tail --family mc --seeds 7003-7006 --times 0,2400,6000

Deterministic for its arguments (work budgets); it takes about a minute per case on one core.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy import stats

__all__ = ["main", "tail_case"]


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    a, b = int(lo), int(hi or lo)
    if a < 0 or b < a:
        raise ValueError(text)
    return list(range(a, b + 1))


def tail_case(family: str, seed: int, t_plan: float, big: int, members: int, draws: int, risk: float,
              dofs) -> dict:
    """One world and plan time: the reference's moments and, per degrees of freedom, the exceedances."""
    from comparisons.suites.mission_common import mission_scenario
    from comparisons.suites.mission_stress import STRESS_TABLES
    from mission.risk import EnsembleLegTimes, home_estimate
    from mission.tomp import TOMP
    from mission.world import World
    from models.uncertainty import Uncertainty
    from planners.base import Termination

    scen = mission_scenario(seed, 35, 10800.0, **(STRESS_TABLES if family == "stress" else {}))
    world = World(scen, seed)
    net, veh = scen.network(), scen.vehicle()
    belief = world.current_belief(t_plan)
    tomp = TOMP("aco", budget=Termination(60.0))
    est = tomp.estimates(net, veh, belief, world.terrain, t_plan, scen.bounds)
    geo = tomp._geometry[2]
    seq = tomp.plan(net, net.start, 10800.0 - t_plan, (), est, seed).sequence
    noise = scen.config["mission"]["observation_noise"]
    ref = EnsembleLegTimes(geo, est.times, Uncertainty.for_measurement(noise, members=big, seed=seed)
                           .members_of(belief, t_plan, 10**6), veh.speed, t_plan, path_sigma=0.0)
    S = ref.route_times(seq).sum(axis=1)
    model = Uncertainty.for_measurement(noise, members=members, seed=seed)
    exceed = {d: [] for d in dofs}
    for stream in range(draws):
        lt = EnsembleLegTimes(geo, est.times, model.members_of(belief, t_plan, stream), veh.speed, t_plan,
                              path_sigma=0.0)  # the reference has no path error either
        dist = lt.route_distribution(seq)
        for d in dofs:
            q = home_estimate(remaining_s=1e12, risk=risk, dof=d, **dist).quantile_s
            exceed[d].append(float(np.mean(S > q)))
    return {"case": f"{family}-{seed}", "t_s": t_plan, "legs": len(seq) - 1, "mean_s": float(S.mean()),
            "sd_s": float(S.std()), "skew": float(stats.skew(S)), "exceed": exceed}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m comparisons.risk_tail", description=__doc__.split("\n\n")[0])
    ap.add_argument("--family", choices=("mc", "stress"), default="mc")
    ap.add_argument("--seeds", default="7000-7003", help="a seed or a range lo-hi")
    ap.add_argument("--times", default="0,2400,6000", help="plan times, s, comma-separated")
    ap.add_argument("--big", type=int, default=4096, help="members of the reference ensemble")
    ap.add_argument("--members", type=int, default=32, help="K of the estimates")
    ap.add_argument("--draws", type=int, default=24, help="independent K-member estimates per case")
    ap.add_argument("--risk", type=float, default=0.001)
    ap.add_argument("--dof", default="6,31", help="degrees of freedom of the t tail to compare, comma-separated")
    a = ap.parse_args(argv)
    try:
        seeds = _seeds(a.seeds)
        times = [float(t) for t in a.times.split(",")]
        dofs = [float(d) for d in a.dof.split(",")]
    except ValueError:
        print("risk_tail: --seeds is N or LO-HI, --times and --dof are comma-separated numbers", file=sys.stderr)
        return 2
    if a.big < 100 or a.members < 2 or a.draws < 1 or not 0 < a.risk < 0.5 or any(t < 0 or t >= 10800 for t in times) \
            or any(d <= 0 for d in dofs):
        print("risk_tail: needs --big >= 100, --members >= 2, --draws >= 1, 0 < --risk < 0.5, plan times in "
              "[0, 10800) s and positive --dof", file=sys.stderr)
        return 2
    every = {d: [] for d in dofs}
    for seed in seeds:
        for t in times:
            r = tail_case(a.family, seed, t, a.big, a.members, a.draws, a.risk, dofs)
            for d in dofs:
                every[d] += r["exceed"][d]
            cols = "  ".join(f"dof {d:g}: {np.mean(v):.4f} (p90 {np.quantile(v, 0.9):.4f})" for d, v in r["exceed"].items())
            print(f"{r['case']:>12} t={t:6.0f} s  legs {r['legs']:2d}  route {r['mean_s']:7.0f} s +- {r['sd_s']:5.0f} "
                  f"(skew {r['skew']:4.1f})  exceedance of the {1 - a.risk:g} quantile: {cols}", flush=True)
    print("all cases: " + "  ".join(f"dof {d:g}: mean {np.mean(v):.4f}, p90 {np.quantile(v, 0.9):.4f}, max "
                                    f"{np.max(v):.4f}" for d, v in every.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
