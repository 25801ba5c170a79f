"""``mission-montecarlo``: N seeded missions end to end (the paper's Fig. 14).

Each case is one seed of the embedded default scenario (Gulf St Vincent,
10 800 s) with its own random network, current, obstacles; the number of
waypoints is drawn uniformly in 20-50 per case, as in the paper's Monte Carlo
runs. Metrics: arrivals, aborts, remaining time, weight, tasks, distance,
mission time, CPU (TOM-P, LOP-P), number of re-plans, collisions in the truth;
over all missions (``summary``): missions with a collision, hit pieces, the
smallest true clearance (median, minimum; m), arrivals, out-of-battery,
remaining time (s) and weight (medians). There is no reference: the suite
compares planner pairs (``ROUTE+PATH``).

Options (``--option key=value``): ``missions`` (number of cases, default 20,
quick 2; the paper ran 200), ``first_seed`` (the cases are seeds
``first_seed .. first_seed + missions - 1``, default 0; a seed keeps its
number of waypoints whatever ``first_seed``), ``waypoints`` (``lo-hi``,
default 20-50, quick 8-12), ``budget`` (the mission's battery time, s, default
10 800, quick 6000),
``guard`` (``risk`` or ``reserve``: the battery guard every mission flies, default the
scenario's, the risk guard; ``both``: each mission flown with both on the same
world and seed, the fixed reserve's outcome in the ``reserve_*`` metrics and
the weight given up in ``weight_given_up``). The report's findings: the
calibration of the plans' stated P_home (with ``calibration.png``) and, with
``guard=both``, the weight given up against the fixed reserve;
``energy`` (``off``, ``fixed`` or ``aware``: the mission
on a battery of the budget's energy at the cruise speed, at that speed or with
the speed a decision and the energy as the objective, with the reserve guard;
``speed_min``, default 0.8 m/s, the slowest speed then; issue 28).
"""
from __future__ import annotations

from comparisons.suites import register_suite
from comparisons.suites.mission_common import SeededMissions, mission_scenario

__all__ = ["MissionMonteCarlo", "mission_scenario"]


@register_suite
class MissionMonteCarlo(SeededMissions):
    name = "mission-montecarlo"
    description = ("Seeded missions of the default scenario with 20-50 waypoints (the paper's Fig. 14): "
                   "arrivals, weight, tasks, distance, time, CPU, re-plans, collisions, clearance.")
    case_prefix = "mc"
    figure_name = "fig14_montecarlo.png"
