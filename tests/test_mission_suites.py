"""The seeded mission families (mission-montecarlo, mission-stress): cases, metrics, report."""
import pytest

from comparisons.suites import SuiteInputError, SuiteOptions, get_suite
from comparisons.suites.mission_common import mission_metrics

SAFETY_KEYS = ("collided", "hit_pieces", "min_land_clearance_m", "min_obstacle_clearance_m", "min_true_clearance_m",
               "arrived", "battery_out", "route_cut", "remaining_time_s", "weight")


@pytest.mark.parametrize("suite,prefix", [("mission-montecarlo", "mc"), ("mission-stress", "stress")])
def test_first_seed_shifts_the_case_seeds_and_a_seed_keeps_its_size(suite, prefix):
    cls = get_suite(suite)
    default = cls(SuiteOptions(extra={"missions": "10"})).cases()
    shifted = cls(SuiteOptions(extra={"missions": "3", "first_seed": "7"})).cases()
    assert [c.params["seed"] for c in default] == list(range(10))
    assert [c.params["seed"] for c in shifted] == [7, 8, 9]
    assert [c.name for c in shifted] == [f"{prefix}-7", f"{prefix}-8", f"{prefix}-9"]
    assert [c.params["waypoints"] for c in shifted] == [c.params["waypoints"] for c in default[7:]]
    assert all(20 <= c.params["waypoints"] <= 50 and c.params["budget"] == 10800.0 for c in default)
    with pytest.raises(SuiteInputError, match="first_seed"):
        cls(SuiteOptions(extra={"first_seed": "x"})).cases()


def _record(**over) -> dict:
    """A mission record as MissionRecord.to_dict() gives it today (legs' violations carry the clearances)."""
    leg = lambda land, obs: {"path_replans": 0, "violations": {"min_land_clearance_m": land,  # noqa: E731
                                                               "min_obstacle_clearance_m": obs}}
    rec = {"route_plans": [{"mission_cost": 3.0, "valid": True}], "legs": [leg(250.0, None), leg(-4.0, 30.0),
                                                                          leg(None, 12.5)],
           "success": False, "arrived": False, "aborted_reason": "battery exhausted 812 m before waypoint 7",
           "remaining_time_s": 0.0, "time_budget_s": 10800.0, "weight_collected": 41.0, "n_tasks_done": 6,
           "distance_m": 25000.0, "collisions": 3, "cpu_route_s": 1.0, "cpu_path_s": 2.0}
    rec.update(over)
    return rec


def test_mission_metrics_of_an_old_style_record_fall_back_to_the_legs():
    m = mission_metrics(_record())
    assert {k: m[k] for k in SAFETY_KEYS} == {
        "collided": True, "hit_pieces": 3, "min_land_clearance_m": -4.0, "min_obstacle_clearance_m": 12.5,
        "min_true_clearance_m": -4.0, "arrived": False, "battery_out": True, "route_cut": False,
        "remaining_time_s": 0.0, "weight": 41.0}
    calm = mission_metrics(_record(collisions=0, aborted_reason=None, legs=[{"path_replans": 0, "violations": {}}]))
    assert calm["collided"] is False and calm["battery_out"] is False
    assert calm["min_land_clearance_m"] is None and calm["min_true_clearance_m"] is None


def test_mission_metrics_read_the_new_record_keys_first():
    rec = _record(collisions=0, arrived=True, success=True, min_land_clearance_m=80.0, min_obstacle_clearance_m=None,
                  battery_out=False, route_cut=True, route_cut_reason="the battery guard cut the route",
                  failure=None, remaining_time_s=640.0)
    del rec["aborted_reason"]  # the new record has none
    m = mission_metrics(rec)
    assert {k: m[k] for k in SAFETY_KEYS} == {
        "collided": False, "hit_pieces": 0, "min_land_clearance_m": 80.0, "min_obstacle_clearance_m": None,
        "min_true_clearance_m": 80.0, "arrived": True, "battery_out": False, "route_cut": True,
        "remaining_time_s": 640.0, "weight": 41.0}
    assert m["message"] == "the battery guard cut the route"
    assert mission_metrics(_record(battery_out=False))["battery_out"] is False  # the flag wins over the message


def test_legs_whose_flown_track_broke_a_kinematic_limit_are_counted():
    legs = [{"path_replans": 2, "violations": {"yaw_rate": 488.1, "pitch": 0.0}},
            {"path_replans": 0, "violations": {"yaw_rate": 0.0, "pitch": 0.3}},
            {"path_replans": 0, "violations": {"yaw_rate": 0.0, "pitch": 0.0, "collision": 5.0}},
            {"path_replans": 0, "violations": {}}]
    assert mission_metrics(_record(legs=legs))["legs_over_limits"] == 2
    assert mission_metrics(_record(legs=legs[2:]))["legs_over_limits"] == 0


def test_the_stress_world_is_hard_and_keeps_the_default_scenario_otherwise():
    from comparisons.suites.mission_common import mission_scenario

    suite = get_suite("mission-stress")(SuiteOptions(quick=True))
    s = mission_scenario(4, 12, 10800.0, True, **suite.scenario_tables())
    cfg = s.config
    assert (cfg["random_obstacles"]["count"], cfg["random_obstacles"]["moving_fraction"]) == (60, 0.6)
    assert cfg["current"]["max_speed"] == 1.8 and cfg["coast"]["source"] == "gulf-st-vincent"
    assert cfg["planners"]["path_cap_s"] == 2.0 and cfg["mission"]["end"] == 12
    d = s.terrain().signed_distance(s.network().positions)
    assert (d <= 1000.0).sum() >= 6 and (d > cfg["network"]["clearance_m"]).all()
    assert "path_cap_s" not in get_suite("mission-stress")().scenario_tables().get("planners", {})


def test_mission_stress_quick_runs_a_mission_and_reports_safety_over_all_runs():
    from comparisons.report import Report, render_markdown, summary_rows

    suite = get_suite("mission-stress")(SuiteOptions(quick=True, extra={"missions": "1", "waypoints": "2"}))
    (case,) = suite.cases()
    row = suite.run(case, "greedy+straight", seed=0, budget_s=120.0)  # the whole mission, in this process
    assert case.name == "stress-0" and set(SAFETY_KEYS) <= set(row)
    assert row["collided"] == (row["hit_pieces"] > 0) and isinstance(row["battery_out"], bool)
    assert row["min_true_clearance_m"] == min(v for v in (row["min_land_clearance_m"],
                                                          row["min_obstacle_clearance_m"]) if v is not None)
    row.update(suite="mission-stress", case=case.name, planner="greedy+straight", run=0, seed=0)
    rep = Report(suite, [case], ["greedy+straight"], [row], {}, 1)
    (planner,) = summary_rows(rep)
    agg = planner["aggregates"]
    assert agg["hit_pieces sum"] == row["hit_pieces"]
    assert agg["collided count_true"] == {"count": int(row["collided"]), "of": 1}
    assert agg["arrived count_true"] == {"count": int(row["arrived"]), "of": 1}
    assert agg["min_true_clearance_m min"] == agg["min_true_clearance_m median"] == row["min_true_clearance_m"]
    md = render_markdown(rep, [planner], [])
    assert "## Over all runs" in md
    assert f"| `greedy+straight` | 1 | {int(row['collided'])}/1 | {row['hit_pieces']} |" in md


def test_guard_both_flies_each_mission_with_both_guards_and_reports_calibration_and_weight(tmp_path):
    """--option guard=both: the same world and seed flown with the risk guard and the fixed reserve; the
    row keeps the reserve's outcome (reserve_*) and the weight given up; the report's findings hold the
    calibration of the stated P_home (both guards' plans) and the weight given up, and the figures the
    reliability diagrams."""
    from comparisons.report import Report
    from comparisons.suites.mission_common import calibration_findings, guard_findings

    opts = {"missions": "2", "waypoints": "4", "guard": "both"}
    suite = get_suite("mission-montecarlo")(SuiteOptions(quick=True, extra=opts))
    assert suite.run_budget_s() == 2 * get_suite("mission-montecarlo")(SuiteOptions(quick=True)).run_budget_s()
    rows = []
    for case in suite.cases():
        row = suite.run(case, "greedy+straight", seed=0, budget_s=240.0)
        assert row["guard"] == "risk" and row["weight_given_up"] == row["reserve_weight"] - row["weight"]
        assert row["extra"]["p_home"] and row["extra"]["reserve_p_home"]  # both guards' plans state P_home
        assert all(0.0 <= p <= 1.0 for p in row["extra"]["p_home"] + row["extra"]["reserve_p_home"])
        row.update(suite=suite.name, case=case.name, planner="greedy+straight", run=0, seed=0)
        rows.append(row)
    rep = Report(suite, suite.cases(), ["greedy+straight"], rows, {}, 1)
    cal = "\n".join(calibration_findings(rep))
    assert "Calibration of P_home: `greedy+straight (risk guard)`" in cal
    assert "Calibration of P_home: `greedy+straight (reserve guard)`" in cal and "no bin holds 30 plans" in cal
    (given,) = [ln for ln in guard_findings(rep) if ln.startswith("On the same 2 missions")]
    assert "with the risk guard" in given and "given up (reserve - risk) median" in given
    figs = suite.figures(rep, tmp_path)
    assert {f.name for f in figs} >= {"calibration-1.png", "calibration-2.png"}
    assert all(f.stat().st_size > 5000 for f in figs)
    with pytest.raises(SuiteInputError, match="guard"):
        get_suite("mission-stress")(SuiteOptions(extra={"guard": "hope"})).cases()
