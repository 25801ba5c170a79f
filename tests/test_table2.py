"""Table 2 means what its legend says, on every row: each column of the
printed table is recomputed from the record's own facts (the route plans'
sequences and estimates, the legs' tracks, times and plans) on a small seeded
mission whose legs include kept path re-plans and a route re-plan."""
import numpy as np
import pytest

from mission.config import MissionConfig
from mission.report import replan_rule, summary_line, table2, table2_legend, weight_made
from mission.synchron import run_mission
from models.scenario import load_scenario
from tests.test_report import SCENARIO as FIGURES_SCENARIO

#: the figures' coastal mission (tests/test_report.py) with a forecast a little off the true current: the
#: legs over- and under-run their estimates (one within the re-plan tolerance, one beyond it); a world
#: update every 150 s re-plans the leg's path from where the vehicle is
SCENARIO = (FIGURES_SCENARIO.replace('[forecast]\nkind = "none"', '[forecast]\nkind = "uniform"\nu = 0.25\nv = 0.30')
            .replace("time_budget_s = 6000", "time_budget_s = 6000\noverrun_tolerance = 0.03\noverrun_tolerance_s = 5")
            .replace('path = "straight"', 'path = "straight"\nreplan_every_s = 150'))

LEG_COLUMNS = ("PP", "E_G", "viol", "path C", "T_CPU", "T_path", "T_eps", "over", "T_left", "FM_re")
PLAN_COLUMNS = ("N_Tsk", "W_M", "Valid", "MC", "T_CPU", "T_M", "T_Total", "P_home", "T_q", "K")


def _parse(text: str, plan_columns=PLAN_COLUMNS, leg_columns=LEG_COLUMNS) -> list[dict]:
    """The printed table as [{"plan": {column: text}, "legs": [{column: text}]}], in print order."""
    blocks, lines = [], text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("M_SEQ-"):
            blocks.append({"plan": dict(zip(plan_columns, lines[i + 2].split())), "legs": []})
        elif line.strip().startswith("PP "):
            k = i + 1
            while k < len(lines) and lines[k].strip():
                blocks[-1]["legs"].append(dict(zip(leg_columns, lines[k].split())))
                k += 1
    return blocks


@pytest.fixture(scope="module")
def mission():
    rec = run_mission(load_scenario(text=SCENARIO)).to_dict()
    blocks = _parse(table2(rec))
    rows = [leg for b in blocks for leg in b["legs"]]
    assert len(rows) == len(rec["legs"]) and len(blocks) == len(rec["route_plans"])
    return rec, blocks, rows


def _close(printed: str, value: float, decimals: int) -> bool:
    return abs(float(printed) - value) <= 0.51 * 10.0 ** -decimals + 1e-9


def test_the_mission_has_kept_path_replans_and_a_route_replan(mission):
    rec, _, _ = mission
    assert sum(leg["path_replans_kept"] for leg in rec["legs"]) >= 3
    assert any(leg["replan"] for leg in rec["legs"]) and len(rec["route_plans"]) >= 2


# --------------------------------------------------------------------------- route-plan rows


def _edge_weight(rec: dict, a: int, b: int) -> tuple[float, bool]:
    for t in rec["network"]["tasks"]:
        if sorted(t["edge"]) == sorted((a, b)):
            return float(t["weight"]), True
    return 1.0, False


def test_n_tsk_and_w_m_count_the_route_tasks_and_one_per_other_edge(mission):
    rec, blocks, _ = mission
    for plan, b in zip(rec["route_plans"], blocks):
        edges = list(zip(plan["sequence"][:-1], plan["sequence"][1:]))
        parts = [_edge_weight(rec, i, j) for i, j in edges]
        assert int(b["plan"]["N_Tsk"]) == sum(task for _, task in parts)
        assert _close(b["plan"]["W_M"], sum(w for w, _ in parts), 0)


def test_t_m_is_the_sum_of_the_legs_t_eps_and_t_total_what_was_left(mission):
    rec, blocks, _ = mission
    left = rec["time_budget_s"]
    for p, (plan, b) in enumerate(zip(rec["route_plans"], blocks)):
        assert _close(b["plan"]["T_M"], sum(plan["t_eps_s"]), 0)
        assert _close(b["plan"]["T_Total"], left, 0)
        mine = [leg for leg in rec["legs"] if leg["plan"] == p]
        left = mine[-1]["remaining_s"] if mine else left


def test_valid_means_the_route_fits_the_battery_as_its_guard_judges(mission):
    rec, blocks, _ = mission
    assert rec["guard"]["kind"] == "risk"  # the default guard: the chance constraint
    for plan, b in zip(rec["route_plans"], blocks):
        passed = plan["p_home"] is not None and plan["p_home"] >= 1.0 - rec["guard"]["risk"]
        assert int(b["plan"]["Valid"]) == int(passed and bool(plan["sequence"]))
    assert any(int(b["plan"]["Valid"]) for b in blocks)


def test_p_home_t_q_and_k_are_the_plans_risk_estimate(mission):
    rec, blocks, _ = mission
    risk, members = rec["guard"]["risk"], rec["guard"]["members"]
    for plan, b in zip(rec["route_plans"], blocks):
        if plan["p_home"] is None:
            assert b["plan"]["P_home"] == b["plan"]["T_q"] == b["plan"]["K"] == "-"
            continue
        # P_home floored to 4 decimals: never printed above the estimate
        assert float(b["plan"]["P_home"]) == pytest.approx(np.floor(plan["p_home"] * 1e4) / 1e4)
        assert float(b["plan"]["P_home"]) <= plan["p_home"]
        # T_q the route time at 1 - risk: within T_Total exactly when P_home >= 1 - risk
        assert plan["quantile"] == pytest.approx(1.0 - risk)
        assert _close(b["plan"]["T_q"], plan["quantile_s"], 0)
        assert (plan["quantile_s"] <= plan["t_total_s"] + 1e-6) == (plan["p_home"] >= 1.0 - risk - 1e-9)
        # K the members the estimate was made with: the guard's
        assert int(b["plan"]["K"]) == plan["members"] == members


def test_mc_is_eq_17(mission):
    rec, blocks, _ = mission
    for plan, b in zip(rec["route_plans"], blocks):
        t_m, t_total = sum(plan["t_eps_s"]), plan["t_total_s"]
        w = sum(_edge_weight(rec, i, j)[0] for i, j in zip(plan["sequence"][:-1], plan["sequence"][1:]))
        mc = abs(t_m - t_total) / t_total + 1.0 / w + (10.0 * (t_m - t_total) / t_total if t_m > t_total else 0.0)
        assert _close(b["plan"]["MC"], mc, 3)


def test_route_t_cpu_is_the_planner_calls(mission):
    rec, blocks, _ = mission
    for plan, b in zip(rec["route_plans"], blocks):
        assert _close(b["plan"]["T_CPU"], plan["cpu_s"], 2)
    assert _close(f"{rec['cpu_route_s']:.2f}", sum(p["cpu_s"] for p in rec["route_plans"]), 2)


# --------------------------------------------------------------------------- leg rows


def test_pp_and_e_g_follow_the_route_plan(mission):
    rec, blocks, _ = mission
    for p, (plan, b) in enumerate(zip(rec["route_plans"], blocks)):
        for k, row in enumerate(b["legs"]):
            assert int(row["PP"]) == k + 1
            assert row["E_G"] == f"{plan['sequence'][k]}-{plan['sequence'][k + 1]}"


def test_t_path_is_the_time_over_the_leg_in_the_truth(mission):
    rec, _, rows = mission
    for leg, row in zip(rec["legs"], rows):
        t = leg["times"]
        assert _close(row["T_path"], t[-1] - t[0], 1)
        assert abs(leg["t_path_s"] - (t[-1] - t[0])) < 1e-6


def test_viol_sums_the_truth_terms_and_path_c_is_the_flown_cost(mission):
    from planners.path.evaluation import VIOLATION_TERMS

    rec, _, rows = mission
    for leg, row in zip(rec["legs"], rows):
        terms = sum(float(leg["violations"].get(k, 0.0)) for k in VIOLATION_TERMS)
        assert _close(row["viol"], terms, 4)
        # path C: the track flown, T_path + 1000 s per unit of violation; not the last re-plan's cost
        assert _close(row["path C"], leg["t_path_s"] + 1000.0 * leg["violation"], 1)
    replanned = [(leg, row) for leg, row in zip(rec["legs"], rows) if leg["path_replans_kept"]]
    assert replanned and all(_close(row["path C"], leg["t_path_s"], 1) for leg, row in replanned)


def test_leg_t_cpu_counts_every_lopp_plan_of_the_leg(mission):
    rec, _, rows = mission
    for leg, row in zip(rec["legs"], rows):
        assert len(leg["plans"]) == 1 + leg["path_replans"]
        assert _close(row["T_CPU"], sum(p["cpu_s"] for p in leg["plans"]), 2)


def test_t_eps_is_the_route_plans_estimate_and_over_the_overrun(mission):
    rec, blocks, _ = mission
    for plan, b in zip(rec["route_plans"], blocks):
        for k, row in enumerate(b["legs"]):
            leg = [x for x in rec["legs"] if x["plan"] == rec["route_plans"].index(plan)][k]
            assert _close(row["T_eps"], plan["t_eps_s"][k], 1)
            assert _close(row["over"], 100.0 * (leg["t_path_s"] - plan["t_eps_s"][k]) / plan["t_eps_s"][k], 1)


def test_t_left_is_the_budget_less_the_time_flown(mission):
    rec, _, rows = mission
    flown = np.cumsum([leg["t_path_s"] for leg in rec["legs"]])
    for row, used in zip(rows, flown):
        assert _close(row["T_left"], rec["time_budget_s"] - used, 1)
    assert abs(rec["remaining_time_s"] - (rec["time_budget_s"] - flown[-1])) < 1e-6


def test_fm_re_follows_the_replan_rule(mission):
    rec, _, rows = mission
    cfg = MissionConfig(time_budget_s=rec["time_budget_s"], **rec["replan_rule"])
    assert rec["replan_rule"] == {"overrun_tolerance": 0.03, "overrun_tolerance_s": 5.0}
    legs = rec["legs"]
    for k, (leg, row) in enumerate(zip(legs, rows)):
        if k == len(legs) - 1:
            assert row["FM_re"] == ("done" if rec["arrived"] else row["FM_re"])
            continue
        new_plan = legs[k + 1]["plan"] == leg["plan"] + 1
        assert row["FM_re"] == str(int(new_plan))
        overran = cfg.overran(leg["t_path_s"], leg["t_eps_s"])
        assert leg["replan_reason"] == ("overrun" if overran else "rest does not fit" if new_plan else "")
    assert any(leg["replan_reason"] == "overrun" for leg in legs)
    assert any(leg["t_path_s"] > leg["t_eps_s"] and not leg["replan"] for leg in legs[:-1])
    # a leg within the tolerance but over T_eps is not re-planned: the rule, not T_path > T_eps alone
    assert cfg.replan_threshold_s(1000.0) == pytest.approx(1035.0)
    assert not cfg.overran(1030.0, 1000.0) and cfg.overran(1036.0, 1000.0)


# --------------------------------------------------------------------------- the summary and the legend


def test_the_summary_says_how_the_weight_is_made(mission):
    rec, _, _ = mission
    tasks = transit = 0.0
    n_tasks = n_transit = 0
    seen = set()
    for leg in rec["legs"]:
        e = tuple(sorted(leg["edge"]))
        if leg["outcome"] != "arrived" or leg["abort"] or e in seen:
            continue
        seen.add(e)
        w, is_task = _edge_weight(rec, *e)
        tasks, n_tasks = (tasks + w, n_tasks + 1) if is_task else (tasks, n_tasks)
        transit, n_transit = (transit, n_transit) if is_task else (transit + w, n_transit + 1)
    assert rec["weight_collected"] == pytest.approx(tasks + transit)
    expect = (f"weight {tasks + transit:.0f} = {tasks:.0f} from {n_tasks} tasks + {transit:.0f} from {n_transit} "
              f"transit leg{'s' if n_transit != 1 else ''} (1 each, W_M's rule)")
    assert weight_made(rec) == expect and expect in summary_line(rec)
    assert (rec["n_task_legs"], rec["n_transit_legs"], rec["n_free_legs"]) == (n_tasks, n_transit, 0)
    old = {k: v for k, v in rec.items() if not k.startswith(("weight_from", "n_task_legs", "n_transit", "n_free"))}
    assert weight_made(old) == f"weight {rec['weight_collected']:.0f} from {rec['n_tasks_done']} tasks"


def test_the_legend_states_the_replan_rule_with_the_records_tolerances(mission):
    rec, _, _ = mission
    legend = table2_legend(rec)
    assert "T_path > T_eps x (1 + 3 %) + 5 s" in " ".join(legend.split())
    n = sum(leg["replan_reason"] == "overrun" for leg in rec["legs"])
    assert f"{n} re-plan{'s' if n != 1 else ''} after an overrun" in replan_rule(rec)
    assert "mission.overrun_tolerance" in replan_rule(None)


def test_docs_table2_is_the_legend():
    from pathlib import Path

    from mission.report import table2_markdown

    doc = Path(__file__).resolve().parents[1] / "docs" / "table2.md"
    assert doc.read_text(encoding="utf-8") == table2_markdown(), (
        "docs/table2.md is stale: run python -m mission.report docs/table2.md")


# --------------------------------------------------------------------------- the energy columns (a battery in Wh)

#: the rows of a mission on a battery in Wh: the energy columns after T_Total and after FM_re (issue 28)
ENERGY_PLAN_COLUMNS = PLAN_COLUMNS[:7] + ("E_M", "E_Total") + PLAN_COLUMNS[7:]
ENERGY_LEG_COLUMNS = LEG_COLUMNS + ("E_path", "E_eps", "E_over", "E_left", "v")


@pytest.fixture(scope="module")
def energy_mission():
    from tests.test_energy_mission import battery
    from tests.test_mission import SMALL

    text = SMALL.format(seed=4, budget=2000.0, route="greedy", path="straight").replace(
        'path = "straight"', 'path = "straight"\nobjective = "energy"')
    rec = run_mission(load_scenario(text=text + battery(2000.0, aware=True))).to_dict()
    text = table2(rec)
    blocks = _parse(text, ENERGY_PLAN_COLUMNS, ENERGY_LEG_COLUMNS)
    rows = [leg for b in blocks for leg in b["legs"]]
    assert rec["arrived"] and len(rows) == len(rec["legs"]) >= 3
    return rec, text, blocks, rows


def test_every_energy_column_printed_is_defined_with_its_unit(energy_mission):
    from mission.report import ENERGY_COLUMNS, TABLE2_COLUMNS

    rec, text, _, _ = energy_mission
    headers = set()
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("N_Tsk"):
            headers |= set(s.split()[:len(ENERGY_PLAN_COLUMNS)])
        elif s.startswith("PP"):
            headers |= set(s.replace("path C", "path_C").split())
    defined = {c.replace(" ", "_") for c, _, _ in TABLE2_COLUMNS}
    energy = {c for c, _, _ in ENERGY_COLUMNS}
    assert energy == {"E_M", "E_Total", "E_path", "E_eps", "E_over", "E_left", "v"} and energy <= headers <= defined
    legend = table2_legend(rec)
    for col, unit, _ in ENERGY_COLUMNS:
        assert f"  {col} " in legend and f"[{unit}]" in legend
    time_legend = table2_legend({"legs": [], "route_plans": []})  # a time budget prints no energy columns
    assert all(f"  {col} " not in time_legend for col in energy)


def test_e_m_is_the_sum_of_the_legs_e_eps_and_e_total_what_was_left(energy_mission):
    rec, _, blocks, _ = energy_mission
    left = rec["energy"]["budget_wh"]
    for p, (plan, b) in enumerate(zip(rec["route_plans"], blocks)):
        assert _close(b["plan"]["E_M"], sum(plan["e_eps_wh"]), 1)
        assert _close(b["plan"]["E_Total"], left, 1) and b["plan"]["T_Total"] == "-"
        mine = [leg for leg in rec["legs"] if leg["plan"] == p]
        left = mine[-1]["energy_left_wh"] if mine else left


def test_e_path_e_eps_e_over_e_left_and_v_are_the_legs_energy(energy_mission):
    rec, _, blocks, rows = energy_mission
    budget, used = rec["energy"]["budget_wh"], 0.0
    lo, hi = rec["vehicle"]["speed_range"]
    for p, (plan, b) in enumerate(zip(rec["route_plans"], blocks)):
        mine = [leg for leg in rec["legs"] if leg["plan"] == p]
        for k, (leg, row) in enumerate(zip(mine, b["legs"])):
            used += leg["e_path_wh"]
            assert _close(row["E_path"], leg["e_path_wh"], 1)
            assert _close(row["E_eps"], plan["e_eps_wh"][k], 1) and leg["e_eps_wh"] == plan["e_eps_wh"][k]
            assert _close(row["E_over"], 100.0 * (leg["e_path_wh"] - leg["e_eps_wh"]) / leg["e_eps_wh"], 1)
            assert _close(row["E_left"], budget - used, 1) and row["T_left"] == "-"
            assert _close(row["v"], leg["mean_speed_m_s"], 2) and lo - 1e-9 <= leg["mean_speed_m_s"] <= hi + 1e-9
    assert rec["energy"]["remaining_wh"] == pytest.approx(budget - used, abs=1e-6)


def test_the_replan_rule_on_energy_takes_the_same_tolerances():
    """On a battery in Wh a leg re-plans when E_path > E_eps (1 + overrun_tolerance) + the energy of
    overrun_tolerance_s at the cruise speed's power (mission.synchron._Mission._overran)."""
    from types import SimpleNamespace

    from mission.synchron import _Mission

    cfg = MissionConfig(time_budget_s=0.0, overrun_tolerance=0.02, overrun_tolerance_s=36.0)
    mission = SimpleNamespace(unit="Wh", cfg=cfg, vehicle=SimpleNamespace(cruise_power_w=100.0))
    leg = SimpleNamespace(t_path_s=100.0, t_eps_s=100.0)
    for e_path, overran in ((11.19, False), (11.21, True)):  # 10 Wh x 1.02 + 36 s x 100 W = 10.2 + 1.0 Wh
        leg.e_path_wh, leg.e_eps_wh = e_path, 10.0
        assert _Mission._overran(mission, leg) is overran
    assert "E_path > E_eps x (1 + mission.overrun_tolerance)" in replan_rule(None)
