"""``mission-stress``: seeded missions in a hard world (issue 11's stress family).

The ``mission-montecarlo`` family (the embedded default scenario, Gulf St
Vincent, one seed per case, 20-50 waypoints, 10 800 s of battery) made hard:
60 random obstacles of which 60 % drift with the current, Lamb vortices up to
1.8 m/s (72 % of the vehicle's 2.5 m/s), and half the waypoints (rounded up)
within 1 km of land (``network.near_land_fraction = 0.5``,
``near_land_m = 1000``; still ``network.clearance_m`` from it). Metrics and
the over-all-missions summary are the Monte Carlo ones: missions with a
collision, hit pieces, the smallest true clearance (median, minimum; m),
arrivals, out-of-battery, remaining time (s), weight. ``--quick`` keeps the
hard world (all 60 obstacles) with 3-5 waypoints, a shorter battery and a
2-s wall-clock cap per path planner call (``planners.path_cap_s``: the
lattice rescue of a blocked leg among the moving obstacles would spend the
30-s default; a smoke test, not a measurement).

Options (``--option key=value``): ``missions`` (number of cases, default 20,
quick 2), ``first_seed`` (the cases are seeds ``first_seed .. first_seed +
missions - 1``, default 0), ``waypoints`` (``lo-hi``, default 20-50, quick
3-5), ``budget`` (the mission's battery time, s, default 10 800, quick 6000),
``guard`` (``risk``, ``reserve`` or ``both``, as for ``mission-montecarlo``:
the battery guard; the report's findings are the same, the calibration of
P_home and, with both guards, the weight given up).
"""
from __future__ import annotations

from comparisons.suites import register_suite
from comparisons.suites.mission_common import SeededMissions

__all__ = ["MissionStress", "STRESS_TABLES"]

#: the scenario overrides of the stress world, {table: {key: value}}
STRESS_TABLES = {
    "random_obstacles": {"count": 60, "moving_fraction": 0.6},
    "current": {"max_speed": 1.8},  # m/s, 72 % of the vehicle's 2.5 m/s
    "network": {"near_land_fraction": 0.5, "near_land_m": 1000.0},
}


@register_suite
class MissionStress(SeededMissions):
    name = "mission-stress"
    description = ("Seeded missions in a hard world: 60 obstacles (60 % moving), currents up to 1.8 m/s, half "
                   "the waypoints within 1 km of land, 20-50 waypoints, 10 800 s; collisions, clearance, "
                   "arrivals, battery, weight.")
    case_prefix = "stress"
    figure_name = "stress_missions.png"
    tables = STRESS_TABLES
    #: a blocked leg's lattice rescue among 36 moving obstacles would spend the whole 30-s cap
    quick_tables = {"planners": {"path_cap_s": 2.0}}
    quick_waypoint_range = (3, 5)  # every leg in this world may take tens of seconds of re-planning
